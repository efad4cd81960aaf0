#!/usr/bin/env bash
# Lower layers never include higher ones: base < motion < gp < maps < synth < app.
set -u
src=${1:?usage: check_layers.sh SRC_DIR}
order=(base motion gp maps synth app)
bad=0
for i in "${!order[@]}"; do
  layer=${order[$i]}
  [ -d "$src/$layer" ] || continue
  for j in "${!order[@]}"; do
    [ "$j" -gt "$i" ] || continue
    higher=${order[$j]}
    if grep -rnE "#include \"$higher/" "$src/$layer" ; then
      echo "layering: $layer includes $higher (above it)"
      bad=1
    fi
  done
done
[ $bad -eq 0 ] && echo "layering: ok"
exit $bad
