// Reference forward kinematics from three.js's BVHLoader, for fk_threejs_test.
// Usage: node threejs_fk.mjs IN.bvh [WEB_DIR]
// Prints {"joints": [...], "frames": [[[x, y, z], ...], ...]} on stdout: the
// world position of every bone (End Sites named "<parent>_end") at every
// frame, in the file's axes and units -- the same form as `posemap fk`.
import { readFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const [input, webArg] = process.argv.slice(2);
if (!input) {
  console.error('usage: node threejs_fk.mjs IN.bvh [WEB_DIR]');
  process.exit(2);
}
const here = dirname(fileURLToPath(import.meta.url));
const web = webArg ? resolve(webArg) : resolve(here, '../../web');
const loaderPath = resolve(web, 'node_modules/three/examples/jsm/loaders/BVHLoader.js');
const threePath = resolve(web, 'node_modules/three/build/three.module.js');
const { BVHLoader } = await import(pathToFileURL(loaderPath).href);
const { Vector3 } = await import(pathToFileURL(threePath).href);

const { skeleton, clip } = new BVHLoader().parse(readFileSync(input, 'utf8'));
const bones = skeleton.bones;  // depth-first, End Sites included (named ENDSITE)
const joints = bones.map((b) => (b.name === 'ENDSITE' && b.parent ? `${b.parent.name}_end` : b.name));

// The loader emits a position then a quaternion track for every non-End-Site
// bone, in bone order.  Set each bone's local transform from the keyframe
// values directly (what the animation mixer does at a keyframe's exact time).
const animated = bones.filter((b) => b.name !== 'ENDSITE');
if (clip.tracks.length !== 2 * animated.length) {
  console.error(`unexpected track count ${clip.tracks.length} for ${animated.length} bones`);
  process.exit(1);
}
const frameCount = clip.tracks.length ? clip.tracks[0].times.length : 0;
const frames = [];
const p = new Vector3();
for (let f = 0; f < frameCount; ++f) {
  animated.forEach((bone, i) => {
    bone.position.fromArray(clip.tracks[2 * i].values, 3 * f);
    bone.quaternion.fromArray(clip.tracks[2 * i + 1].values, 4 * f);
  });
  bones[0].updateMatrixWorld(true);
  frames.push(bones.map((b) => b.getWorldPosition(p).toArray()));
}
process.stdout.write(JSON.stringify({ joints, frames }));
