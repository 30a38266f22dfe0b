#!/usr/bin/env bash
# scripts/hdr_walk.sh OUT [jm_synth options...]: a generator walk as SDR, PQ and HLG video, each run
# through the whole pipeline (fit on frames 1-21) and evaluated against the walk's truth (README,
# "HDR video"). OUT/synth holds the walk (jm_synth --hdr writes each frame's unclipped radiance as
# 10-bit Y'CbCr), OUT/{sdr,pq,hlg}.mp4 the clips (lossless: 8-bit RGB, 10-bit HEVC), OUT/ws_* the
# workspaces and OUT/eval_*.txt the evaluations. BUILD (default build) holds jolimas and jm_synth.
set -euo pipefail
out=$1
shift
build=${BUILD:-build}
mkdir -p "$out"
for t in pq hlg; do
  rm -rf "$out/synth_$t"
  "$build/jm_synth" "$out/synth_$t" --hdr "$t" "$@" > /dev/null
done
size=$(head -c 24 "$out/synth_pq/images/frame_0001.png" | od -An -tu1 -j16 | awk '{print ($1*2^24+$2*2^16+$3*2^8+$4) "x" ($5*2^24+$6*2^16+$7*2^8+$8)}')
ffmpeg -loglevel error -y -framerate 30 -i "$out/synth_pq/images/frame_%04d.png" -c:v libx264rgb -crf 0 -pix_fmt bgr24 "$out/sdr.mp4"
for t in pq hlg; do
  trc=$([ "$t" = pq ] && echo smpte2084 || echo arib-std-b67)
  ffmpeg -loglevel error -y -f rawvideo -pix_fmt yuv420p10le -s "$size" -framerate 30 -i "$out/synth_$t/hdr.yuv" -c:v libx265 \
    -x265-params lossless=1:log-level=error -pix_fmt yuv420p10le -color_trc "$trc" -color_primaries bt2020 -colorspace bt2020nc \
    -color_range tv "$out/$t.mp4"
  rm "$out/synth_$t/hdr.yuv"
done
for v in sdr pq hlg; do
  rm -rf "$out/ws_$v"
  rc=0
  "$build/jolimas" run "$out/$v.mp4" -o "$out/ws_$v" -q --set quadrics.fit_frames=1-21 || rc=$?
  echo "$v: exit $rc"
  [ $rc -eq 0 ] && "$build/jolimas" eval "$out/ws_$v" "$out/synth_pq" -o "$out/eval_$v.json" > "$out/eval_$v.txt" && sed -n '1p;/^masks/,$p' "$out/eval_$v.txt"
done
