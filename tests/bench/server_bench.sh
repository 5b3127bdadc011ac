#!/usr/bin/env bash
# The HTTP bench (not a test): wrk on loopback against a real `veneer serve`, bounded in time.
#   tests/bench/server_bench.sh [BUILD_DIR]     needs wrk (docker/packages-bench.txt)
# Prints one line per case: requests/s, p50/p99 latency, errors; then lod.glb first and cached
# latency on a ~100K-triangle model and `veneer build -j 2` throughput on the shared models.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$root/build}"
veneer="$build/cli/veneer"
shared="$root/../shared/data/models"
tmp="$(mktemp -d)"
trap 'kill $pid 2>/dev/null || true; rm -rf "$tmp"' EXIT
store="$tmp/store"
"$veneer" build --store "$store" -j 2 "$root/tests/data/models/sofa_03/sofa_03_1k.gltf" >/dev/null
port=18480
"$veneer" serve --store "$store" --port $port --threads 16 --quiet > "$tmp/serve.log" 2>&1 &
pid=$!
for _ in $(seq 50); do curl -sf "http://127.0.0.1:$port/healthz" >/dev/null && break; sleep 0.1; done
id="$(curl -s "http://127.0.0.1:$port/v1/models" | sed -E 's/.*"id":"([0-9a-f]{32})".*/\1/')"
base="http://127.0.0.1:$port/v1/models/$id"
run() {  # name url
  local out
  out="$(wrk -t2 -c64 -d4s --latency "$2")"
  local rps p50 p99 errs
  rps="$(awk '/Requests\/sec/ {print $2}' <<<"$out")"
  p50="$(awk '$1=="50%" {print $2}' <<<"$out")"
  p99="$(awk '$1=="99%" {print $2}' <<<"$out")"
  errs="$(awk '/Non-2xx|Socket errors/ {printf "%s ", $0}' <<<"$out")"
  printf '%-22s %10s req/s  p50 %8s  p99 %8s  errors: %s\n' "$1" "$rps" "$p50" "$p99" "${errs:-0}"
}
run "batch GET" "$base/batches/0"
run "manifest GET" "$base"
run "base GET" "$base/base"
# lod.glb on a ~100K-triangle model: first materialization vs cached
if [ -f "$shared/ToyCar/glTF/ToyCar.gltf" ]; then
  "$veneer" build --store "$store" "$shared/ToyCar/glTF/ToyCar.gltf" >/dev/null
  kill $pid; wait $pid 2>/dev/null || true
  "$veneer" serve --store "$store" --port $port --quiet > "$tmp/serve.log" 2>&1 &
  pid=$!
  for _ in $(seq 50); do curl -sf "http://127.0.0.1:$port/healthz" >/dev/null && break; sleep 0.1; done
  for m in $(curl -s "http://127.0.0.1:$port/v1/models" | grep -oE '"faces":[0-9]+,"id":"[0-9a-f]{32}"' | sort -t: -k2 -n | tail -1 | grep -oE '[0-9a-f]{32}'); do
    first="$(curl -s -o /dev/null -w '%{time_total}' "http://127.0.0.1:$port/v1/models/$m/lod.glb?ratio=0.5")"
    cached="$(curl -s -o /dev/null -w '%{time_total}' "http://127.0.0.1:$port/v1/models/$m/lod.glb?ratio=0.5")"
    printf '%-22s first %.3f s, cached %.4f s\n' "lod.glb ToyCar 50%" "$first" "$cached"
  done
fi
# build throughput
models=()
for m in GlamVelvetSofa/glTF-Binary/GlamVelvetSofa.glb SheenChair/glTF/SheenChair.gltf WickerChair/glTF-Binary/WickerChair.glb \
         sofa_03/sofa_03_1k.gltf wooden_bookshelf_worn/wooden_bookshelf_worn_1k.gltf painted_wooden_cabinet/painted_wooden_cabinet_1k.gltf; do
  [ -f "$shared/$m" ] && models+=("$shared/$m")
done
if [ ${#models[@]} -gt 0 ]; then
  start=$(date +%s.%N)
  "$veneer" build --store "$tmp/store2" -j 2 "${models[@]}" >/dev/null
  end=$(date +%s.%N)
  printf '%-22s %d models in %.1f s\n' "veneer build -j 2" "${#models[@]}" "$(awk -v a="$start" -v b="$end" 'BEGIN {print b - a}')"
fi
