#!/usr/bin/env bash
# The floors, bottom up: core -> io -> sfm -> specular -> pipeline, and pipeline's rooms, bottom up:
# workspace -> run -> report -> stages -> eval -> batch -> cli. A file includes only headers of its
# own floor or lower ones (includes are resolved against the including file's folder); only
# io/cv.cpp includes OpenCV and only specular/lsq.cpp Ceres; pipeline/ holds no file outside its
# rooms; and each workspace file's name is written only by its one owner (plus the stage table,
# which lists every stage's outputs, and the guard, which reserves the root files), so no other
# module reads or writes it behind the owner's back.
# Usage: check_layers.sh [ROOT] (default: the checkout this script is in). Prints every violation
# and exits 1 if there is one.
set -euo pipefail
root=${1:-"$(dirname "$0")/.."}
cd "$root"
floors=(core io sfm specular pipeline/workspace pipeline/run pipeline/report pipeline/stages pipeline/eval pipeline/batch pipeline/cli)
bad=0
say() { echo "layers: $*" >&2; bad=1; }

# dir/inc with . and .. folded, into $norm (no subprocess: this runs for every include)
normalise() {
  local IFS=/ part out=()
  for part in $1; do
    case "$part" in
      "" | .) ;;
      ..) [ ${#out[@]} -gt 0 ] && unset 'out[${#out[@]}-1]' ;;
      *) out+=("$part") ;;
    esac
  done
  norm="${out[*]}"
}

for f in pipeline/*; do
  [ -f "$f" ] && say "$f lies in pipeline/ outside its rooms (${floors[*]:4})"
done

# every source file with its floor's index
declare -A floor_index
files=()
for i in "${!floors[@]}"; do
  floor_index[${floors[$i]}]=$i
  for src in "${floors[$i]}"/*.c "${floors[$i]}"/*.cpp "${floors[$i]}"/*.h; do
    [ -e "$src" ] && files+=("$src")
  done
done
file_floor() { # the floor of a path below one ($1), into $ff
  ff=""
  local f
  for f in "${floors[@]}"; do
    case "$1" in "$f"/*) [ ${#f} -gt ${#ff} ] && ff=$f ;; esac
  done
}

while IFS= read -r hit; do
  src=${hit%%:*}
  inc=${hit#*\"}
  inc=${inc%%\"*}
  normalise "${src%/*}/$inc"
  [ -e "$norm" ] || continue
  file_floor "$src"; floor=$ff
  file_floor "$norm"; tf=$ff
  [ -n "$tf" ] || continue
  if [ "${floor_index[$tf]}" -gt "${floor_index[$floor]}" ]; then
    say "$src includes \"$inc\": $tf is above $floor"
  fi
done < <(grep -HE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "${files[@]}")
while IFS= read -r src; do
  [ "$src" = io/cv.cpp ] || say "$src includes OpenCV (only io/cv.cpp may)"
done < <(grep -lE '^[[:space:]]*#[[:space:]]*include[[:space:]]*<opencv' "${files[@]}" || true)
while IFS= read -r src; do
  [ "$src" = specular/lsq.cpp ] || say "$src includes Ceres (only specular/lsq.cpp may)"
done < <(grep -lE '^[[:space:]]*#[[:space:]]*include[[:space:]]*<ceres' "${files[@]}" || true)

# workspace file -> the one file that reads and writes it
owners=(
  "frames.json pipeline/workspace/frames_file.c"
  "plane.json pipeline/workspace/plane_file.c"
  "detections.json pipeline/workspace/detections_file.c"
  "tracks.json pipeline/workspace/tracks_file.c"
  "lights.json pipeline/workspace/lights_file.c"
  "plane_diffuse.exr pipeline/workspace/diffuse_file.c"
  "plane_diffuse.png pipeline/workspace/diffuse_file.c"
  "manifest.json pipeline/workspace/guard.c"
  "eval.json pipeline/workspace/guard.c"
  "config.ini pipeline/run/config.c"
  "report.json pipeline/report/report.c"
  "predictions.json pipeline/stages/predict.c"
  "summary.json pipeline/workspace/sfm_summary.c"
)
for o in "${owners[@]}"; do
  name=${o%% *} owner=${o#* }
  while IFS= read -r hit; do
    file=${hit%%:*}
    case "$file" in "$owner" | pipeline/stages/table.c | pipeline/workspace/guard.c) continue ;; esac
    say "$hit: names $name, which only $owner reads and writes"
  done < <(grep -rnE "[\"/]${name//./\\.}\"" --include=*.c pipeline || true)
done

[ $bad -eq 0 ] && echo "layers: core < io < sfm < specular < pipeline (workspace < run < report < stages < eval < batch < cli) respected; one owner per workspace file"
exit $bad
