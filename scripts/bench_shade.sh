#!/bin/sh
# Times shaded renders (issue #35) of the Utah teapot (patches and the corpus OBJ) and the corpus
# cow with the release binary: `scripts/bench_shade.sh [runs]` (default 3), from the project root,
# with ../shared/corpus beside it. Results are in BENCHMARKS.md ("Shading").
set -eu
runs=${1:-3}
bin=${PENPLOT:-target/release/penplot}
models=../shared/corpus/models
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cp "$models/teapot.obj" "$models/cow.obj" "$dir/"
cat > "$dir/teapot.toml" <<'T'
[[wireframe]]
model = "teapot"
projection = "perspective"
camera = { eye = [6, -8, 6], target = [0, 0, 1.2], up = [0, 0, 1], fov = 35 }
size = 150
shade = { model = "smooth" }
T
sed 's/model = "smooth"/model = "smooth", follow = "surface"/' "$dir/teapot.toml" > "$dir/teapot_surface.toml"
for m in teapot cow; do
  cat > "$dir/${m}_obj.toml" <<T
[[wireframe]]
model = "$m.obj"
rotate = [90, 0, 0]
projection = "isometric"
size = 150
shade = { model = "smooth" }
T
done
for s in teapot teapot_surface teapot_obj cow_obj; do
  i=0
  while [ "$i" -lt "$runs" ]; do
    /usr/bin/time -f "$s.toml: %e s, %M KB" "$bin" render "$dir/$s.toml" -o "$dir/$s.svg"
    i=$((i + 1))
  done
  printf '%s.toml: %s strokes\n' "$s" "$(grep -c '<path\|<polyline' "$dir/$s.svg")"
done
