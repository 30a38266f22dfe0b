#!/usr/bin/env bash
# The floors, bottom up: core -> io -> sfm -> specular -> pipeline. A file includes only headers of
# its own floor or lower ones; only io/cv.cpp includes OpenCV and only specular/lsq.cpp Ceres.
# Prints every violation and exits 1 if there is one.
set -euo pipefail
cd "$(dirname "$0")/.."
floors=(core io sfm specular pipeline)
bad=0
for i in "${!floors[@]}"; do
  floor=${floors[$i]}
  allowed=" ${floors[*]:0:$((i + 1))} "
  for src in "$floor"/*.c "$floor"/*.cpp "$floor"/*.h; do
    [ -e "$src" ] || continue
    while IFS= read -r inc; do
      case "$inc" in
        ../*/*) dir=${inc#../}; dir=${dir%%/*} ;;
        */*) dir=${inc%%/*} ;;
        *) dir=$floor ;;
      esac
      if [[ "$allowed" != *" $dir "* ]]; then
        echo "layers: $src includes \"$inc\": $dir is above $floor" >&2
        bad=1
      fi
    done < <(sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' "$src")
    if grep -qE '^[[:space:]]*#[[:space:]]*include[[:space:]]*<opencv' "$src" && [ "$src" != io/cv.cpp ]; then
      echo "layers: $src includes OpenCV (only io/cv.cpp may)" >&2
      bad=1
    fi
    if grep -qE '^[[:space:]]*#[[:space:]]*include[[:space:]]*<ceres' "$src" && [ "$src" != specular/lsq.cpp ]; then
      echo "layers: $src includes Ceres (only specular/lsq.cpp may)" >&2
      bad=1
    fi
  done
done
[ $bad -eq 0 ] && echo "layers: core < io < sfm < specular < pipeline respected"
exit $bad
