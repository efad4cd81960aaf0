// The 3-D view: a skeleton drawn as bones (cylinders) and joints (spheres),
// coloured by body part, over a ground grid, with an orbit camera.  An
// optional translucent "ghost" shows the base pose of the pose maps.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { PART_COLORS } from './colors.js';

class Figure {
  constructor(scene, { opacity = 1, tint = null } = {}) {
    this.scene = scene;
    this.opacity = opacity;
    this.tint = tint;
    this.group = new THREE.Group();
    scene.add(this.group);
    this.bones = null;
    this.joints = null;
  }

  bounds() {
    return this.box;
  }

  build(parents, partOf, size, root = 0) {
    this.group.clear();
    this.parents = parents;
    // Joints above the pelvis (e.g. Bandai's constant joint_Root on the
    // floor) are not drawn: a bone from the floor to the hips is not a bone.
    this.hidden = new Set();
    for (let a = parents[root]; a >= 0; a = parents[a]) this.hidden.add(a);
    const bonesIdx = [];
    for (let j = 0; j < parents.length; j++) if (parents[j] >= 0 && !this.hidden.has(parents[j])) bonesIdx.push(j);
    this.boneChildren = bonesIdx;
    const radius = size * 0.012;
    const transparent = this.opacity < 1;
    const cyl = new THREE.CylinderGeometry(radius, radius * 0.8, 1, 10, 1);
    cyl.translate(0, 0.5, 0); // base at the parent, length along +Y
    const boneMat = new THREE.MeshStandardMaterial({
      roughness: 0.55, metalness: 0.05, transparent, opacity: this.opacity, depthWrite: !transparent,
    });
    this.bones = new THREE.InstancedMesh(cyl, boneMat, Math.max(1, bonesIdx.length));
    this.bones.count = bonesIdx.length;
    const sph = new THREE.SphereGeometry(radius * 1.55, 14, 10);
    const jointMat = new THREE.MeshStandardMaterial({
      roughness: 0.4, metalness: 0.1, transparent, opacity: this.opacity, depthWrite: !transparent,
    });
    this.joints = new THREE.InstancedMesh(sph, jointMat, parents.length);
    const colour = new THREE.Color();
    bonesIdx.forEach((j, i) => {
      colour.set(this.tint ?? PART_COLORS[partOf?.[j] ?? 4]);
      this.bones.setColorAt(i, colour);
    });
    for (let j = 0; j < parents.length; j++) {
      colour.set(this.tint ?? '#e8eaed');
      this.joints.setColorAt(j, colour);
    }
    this.bones.frustumCulled = false;
    this.joints.frustumCulled = false;
    this.group.add(this.bones, this.joints);
  }

  // positions: flat [x, y, z, x, y, z, ...] or array of [x, y, z]
  set(positions, offset = [0, 0, 0]) {
    if (!this.bones) return;
    const P = (j) => {
      if (typeof positions[0] === 'number') {
        return [positions[3 * j] - offset[0], positions[3 * j + 1] - offset[1], positions[3 * j + 2] - offset[2]];
      }
      const p = positions[j];
      return [p[0] - offset[0], p[1] - offset[1], p[2] - offset[2]];
    };
    // Bounds of the drawn figure (scene coordinates), for "frame".
    const lo = [Infinity, Infinity, Infinity];
    const hi = [-Infinity, -Infinity, -Infinity];
    const n = typeof positions[0] === 'number' ? positions.length / 3 : positions.length;
    for (let j = 0; j < n; j++) {
      const q = P(j);
      for (let k = 0; k < 3; k++) {
        lo[k] = Math.min(lo[k], q[k]);
        hi[k] = Math.max(hi[k], q[k]);
      }
    }
    this.box = { min: lo, max: hi };
    const m = new THREE.Matrix4();
    const a = new THREE.Vector3();
    const b = new THREE.Vector3();
    const dir = new THREE.Vector3();
    const q = new THREE.Quaternion();
    const up = new THREE.Vector3(0, 1, 0);
    const s = new THREE.Vector3();
    this.boneChildren.forEach((j, i) => {
      a.fromArray(P(this.parents[j]));
      b.fromArray(P(j));
      dir.subVectors(b, a);
      const len = dir.length();
      if (len < 1e-9) {
        m.makeScale(0, 0, 0);
      } else {
        q.setFromUnitVectors(up, dir.multiplyScalar(1 / len));
        s.set(1, len, 1);
        m.compose(a, q, s);
      }
      this.bones.setMatrixAt(i, m);
    });
    for (let j = 0; j < this.parents.length; j++) {
      if (this.hidden.has(j)) {
        m.makeScale(0, 0, 0);
      } else {
        a.fromArray(P(j));
        m.makeTranslation(a.x, a.y, a.z);
      }
      this.joints.setMatrixAt(j, m);
    }
    this.bones.instanceMatrix.needsUpdate = true;
    this.joints.instanceMatrix.needsUpdate = true;
  }

  set visible(v) {
    this.group.visible = v;
  }
}

export class Viewer {
  constructor(container) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setClearColor(0x111316, 1);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.fog = new THREE.Fog(0x111316, 10, 40);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.12;
    this.controls.addEventListener('change', () => this.invalidate());
    this.controls.addEventListener('start', () => (this.userMoved = true));
    this.scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x30281e, 1.4));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(3, 6, 4);
    this.scene.add(sun);
    this.figure = new Figure(this.scene);
    this.ghost = new Figure(this.scene, { opacity: 0.22, tint: '#9aa4b1' });
    this.ghost.visible = false;
    // A floor before any model is loaded (replaced to the skeleton's scale).
    this.grid = new THREE.GridHelper(8, 32, 0x4a525c, 0x262b31);
    this.scene.add(this.grid);
    // A soft shadow under the figure's root, and the motion's root path on
    // the floor (its trail): where the figure stands and where it goes.
    this.shadow = new THREE.Mesh(
      new THREE.CircleGeometry(1, 40),
      new THREE.MeshBasicMaterial({ color: 0x000000, transparent: true, opacity: 0.38, depthWrite: false }),
    );
    this.shadow.rotation.x = -Math.PI / 2;
    this.shadow.scale.setScalar(0.2);
    this.scene.add(this.shadow);
    this.trail = null;
    this.camera.position.set(2.2, 1.6, 3.8);
    this.controls.target.set(0, 0.6, 0);
    this.controls.update();
    this.onRendered = [];
    this.resize();
    new ResizeObserver(() => this.resize()).observe(container);
    this.loop();
  }

  // skeleton: { parents, part_of_joint, size, ground }
  setSkeleton(sk) {
    this.size = sk.size;
    this.ground = sk.ground;
    this.figure.build(sk.parents, sk.part_of_joint, sk.size, sk.root ?? 0);
    this.ghost.build(sk.parents, sk.part_of_joint, sk.size, sk.root ?? 0);
    if (this.grid) this.scene.remove(this.grid);
    const extent = sk.size * 8;
    this.grid = new THREE.GridHelper(extent, 32, 0x4a525c, 0x262b31);
    this.grid.position.y = sk.ground;
    this.scene.add(this.grid);
    this.shadow.scale.setScalar(sk.size * 0.16);
    this.shadow.position.y = sk.ground + sk.size * 0.002;
    this.setTrail(null);
    this.camera.near = sk.size * 0.01;
    this.camera.far = sk.size * 100;
    this.camera.updateProjectionMatrix();
    // Frame everything the training poses reach, from the ground to the
    // highest joint (a ladder climb stays in view without the camera moving).
    const H = Math.max(sk.size * 0.6, (sk.top ?? sk.ground + sk.size) - sk.ground);
    const cy = sk.ground + H * 0.5;
    this.frameCy = cy;
    this.frameH = H;
    const d = this.frameDistance();
    this.controls.target.set(0, cy, 0);
    this.camera.position.set(d * 0.5, cy + H * 0.18, d * 0.86);
    this.userMoved = false;
    this.scene.fog.near = d * 1.2;
    this.scene.fog.far = d * 4;
    this.controls.update();
    this.follow = null;
    this.invalidate();
  }

  // Camera presets.  reset: the framing of the training poses; frame: the
  // current figure's bounds; front/side/top: the same distance from those
  // directions.
  view(kind) {
    const t = this.controls.target;
    const d = this.camera.position.distanceTo(t);
    if (kind === 'reset' && this.frameCy !== undefined) {
      const H = this.frameH;
      const dd = this.frameDistance();
      t.set(this.followX ?? 0, this.frameCy, this.followZ ?? 0);
      this.camera.position.set(t.x + dd * 0.5, this.frameCy + H * 0.18, t.z + dd * 0.86);
    } else if (kind === 'frame') {
      const b = this.figure.bounds?.();
      if (b) {
        const c = [(b.min[0] + b.max[0]) / 2, (b.min[1] + b.max[1]) / 2, (b.min[2] + b.max[2]) / 2];
        const r = Math.max(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2], 1e-6);
        const dd = (r * 0.75) / Math.tan((this.camera.fov * Math.PI) / 360);
        const dir = this.camera.position.clone().sub(t).normalize();
        t.set(c[0], c[1], c[2]);
        this.camera.position.set(c[0] + dir.x * dd, c[1] + dir.y * dd, c[2] + dir.z * dd);
      }
    } else if (kind === 'front') {
      this.camera.position.set(t.x, t.y, t.z + d);
    } else if (kind === 'side') {
      this.camera.position.set(t.x + d, t.y, t.z);
    } else if (kind === 'top') {
      this.camera.position.set(t.x, t.y + d, t.z + d * 1e-3);
    }
    this.camera.lookAt(t);
    this.controls.update();
    this.invalidate();
  }

  // Shows one pose; `centre` moves the root's ground position to the origin
  // (hover poses), otherwise the camera follows the root (playback).
  setPose(positions, { centre = true, root = 0 } = {}) {
    const p = typeof positions[0] === 'number' ? [positions[3 * root], positions[3 * root + 2]] : [positions[root][0], positions[root][2]];
    const ry = typeof positions[0] === 'number' ? positions[3 * root + 1] : positions[root][1];
    if (centre) {
      this.figure.set(positions, [p[0], 0, p[1]]);
      this.shadow.position.x = 0;
      this.shadow.position.z = 0;
      this.followTo(0, 0);
      this.followHeight(null);
    } else {
      const o = this.origin ?? [0, 0];
      this.figure.set(positions, [o[0], 0, o[1]]);
      this.shadow.position.x = p[0] - o[0];
      this.shadow.position.z = p[1] - o[1];
      this.followTo(p[0] - o[0], p[1] - o[1]);
      this.followHeight(ry);
    }
    // The trail belongs to the motion: a centred pose (a hover) hides it.
    if (this.trail) this.trail.visible = !centre;
    this.lastPoseAt = performance.now();
    this.invalidate();
  }

  // The motion's root path on the floor, relative to where it starts
  // ([x0, z0, x1, z1, ...]); null removes it.  Dim, so it never reads as
  // the figure.
  setTrail(xz) {
    if (this.trail) {
      this.scene.remove(this.trail);
      this.trail.geometry.dispose();
      this.trail = null;
    }
    if (xz && xz.length >= 4) {
      const y = (this.ground ?? 0) + (this.size ?? 1) * 0.003;
      const n = xz.length / 2;
      const arr = new Float32Array(n * 3);
      for (let i = 0; i < n; i++) {
        arr[3 * i] = xz[2 * i];
        arr[3 * i + 1] = y;
        arr[3 * i + 2] = xz[2 * i + 1];
      }
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(arr, 3));
      this.trail = new THREE.Line(g, new THREE.LineBasicMaterial({ color: 0x4f4420 }));
      this.scene.add(this.trail);
    }
    this.invalidate();
  }

  // Playback: positions are relative to where the motion starts.
  setOrigin(xz) {
    this.origin = xz;
  }

  setGhost(positions, root = 0) {
    if (!positions) {
      this.ghost.visible = false;
    } else {
      const p = typeof positions[0] === 'number' ? [positions[3 * root], positions[3 * root + 2]] : [positions[root][0], positions[root][2]];
      this.ghost.set(positions, [p[0], 0, p[1]]);
      this.ghost.visible = true;
    }
    this.invalidate();
  }

  // Playback: a root that leaves the framed band (a reconstruction far below
  // the ground or above the highest training pose) pulls the camera along
  // vertically; null returns to the framing of the training poses.
  followHeight(y) {
    if (this.frameCy === undefined) return;
    let ty = this.frameCy;
    const band = 0.2 * this.frameH;
    if (y !== null && Number.isFinite(y)) ty = Math.min(Math.max(ty, y - band), y + band);
    const dy = ty - this.controls.target.y;
    if (dy) {
      this.controls.target.y += dy;
      this.camera.position.y += dy;
    }
  }

  // Moves the camera target (and camera) so the figure stays in view.
  followTo(x, z) {
    if (this.noFollow) return;
    const dx = x - (this.followX ?? 0);
    const dz = z - (this.followZ ?? 0);
    this.followX = x;
    this.followZ = z;
    if (dx || dz) {
      this.controls.target.x += dx;
      this.controls.target.z += dz;
      this.camera.position.x += dx;
      this.camera.position.z += dz;
      if (this.grid) {
        // keep the grid under the figure, snapped to its cells
        const cell = (this.size * 8) / 32;
        this.grid.position.x = Math.round(x / cell) * cell;
        this.grid.position.z = Math.round(z / cell) * cell;
      }
    }
  }

  // The distance that shows the whole figure (ground to the highest joint,
  // the arms' reach across) in this view's aspect, with a margin: the first
  // view and "reset" never cut the head or the feet off (item 16).
  frameDistance() {
    const H = this.frameH * 1.2;
    const W = Math.max(this.frameH * 0.9, (this.size ?? this.frameH) * 1.2);
    const t = Math.tan((this.camera.fov * Math.PI) / 360);
    return Math.max(H / 2 / t, W / 2 / (t * this.camera.aspect));
  }

  resize() {
    const r = this.container.getBoundingClientRect();
    const w = Math.max(1, r.width);
    const h = Math.max(1, r.height);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = '100%';
    this.renderer.domElement.style.height = '100%';
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    // Until the user moves the camera, a new size keeps the whole figure framed.
    if (this.frameCy !== undefined && !this.userMoved) this.view('reset');
    this.invalidate();
  }

  invalidate() {
    this.needsRender = true;
  }

  loop() {
    requestAnimationFrame(() => this.loop());
    const moved = this.controls.update();
    if (!this.needsRender && !moved) return;
    this.needsRender = false;
    this.renderer.render(this.scene, this.camera);
    const cbs = this.onRendered;
    this.onRendered = [];
    for (const fn of cbs) fn();
  }

  // Resolves after the next frame is drawn (for latency measurements).
  rendered() {
    return new Promise((resolve) => {
      this.onRendered.push(resolve);
      this.invalidate();
    });
  }
}
