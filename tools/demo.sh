#!/usr/bin/env bash
# The main job on the bundled sample character: builds, then bakes its walk cycle with foot
# planting and prints the before/after table and the paths of the glTF, EXR and HTML outputs.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh release
ikgraph=build/release/tools/ikgraph/ikgraph
walker=build/release/samples/walker.glb
out=build/release/demo
mkdir -p "$out"
echo "\$ ikgraph info $walker"
"$ikgraph" info "$walker"
echo
echo "\$ ikgraph bake samples/graphs/walker_foot_plant.json --input $walker --output $out/walker_planted.glb --exr $out/walker_planted.exr --html $out/walker_planted.html --report $out/walker_planted.report.json"
"$ikgraph" bake samples/graphs/walker_foot_plant.json --input "$walker" \
  --output "$out/walker_planted.glb" --exr "$out/walker_planted.exr" \
  --html "$out/walker_planted.html" --report "$out/walker_planted.report.json"
echo
echo "outputs:"
for f in walker_planted.glb walker_planted.exr walker_planted.html walker_planted.report.json; do
  echo "  $(pwd)/$out/$f"
done
