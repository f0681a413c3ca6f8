#!/usr/bin/env bash
# Renders docs/viz_walk.png: a 6-step walk in process, 0.6 s of its log (mid-walk) converted
# to .rrd, opened in the rerun viewer of the test venv under Xvfb with software Vulkan
# (apt: xvfb mesa-vulkan-drivers), screenshot at the end of the slice, scaled to 1600x900.
set -euo pipefail
cd "$(dirname "$0")/.."
draco=${CARGO_TARGET_DIR:-target}/release/draco
dir=$(mktemp -d)
"$draco" sim --scenario walk --steps 6 --step-length 0.2 --in-process --log "$dir/walk.lcmlog" > /dev/null
"$draco" log to-rrd "$dir/walk.lcmlog" "$dir/slice.rrd" --from 6.4 --to 7.0
# the viewer exits with 102 after --screenshot-to; the file is what counts
xvfb-run -a -s "-screen 0 1600x900x24" env WGPU_BACKEND=vulkan .venv/bin/rerun "$dir/slice.rrd" \
  --window-size 1600x900 --screenshot-to "$dir/shot.png" > "$dir/viewer.log" 2>&1 || true
test -s "$dir/shot.png" || { cat "$dir/viewer.log"; exit 1; }
.venv/bin/python -c "
from PIL import Image
Image.open('$dir/shot.png').resize((1600, 900), Image.LANCZOS).save('docs/viz_walk.png', optimize=True)"
rm -rf "$dir"
echo "wrote docs/viz_walk.png"
