#!/usr/bin/env bash
# Load under writes (bounded, loopback only): wrk reads manifests, batches and lod.glb while a
# client uploads models that build meanwhile. Fails on any 5xx or socket error, or when the
# server's resident memory passes a bound. Needs wrk (docker/packages-bench.txt).
#   tests/load/load_test.sh [BUILD_DIR] [SECONDS per phase, default 8] [RSS bound MB, default 1500]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$root/build}"
seconds="${2:-8}"
rss_bound_mb="${3:-1500}"
veneer="$build/cli/veneer"
tmp="$(mktemp -d)"
pid=""
trap '[ -n "$pid" ] && kill $pid 2>/dev/null; rm -rf "$tmp"' EXIT
models="$root/tests/data/models"
"$veneer" build --store "$tmp/store" "$models/sofa_03/sofa_03_1k.gltf" >/dev/null
port=18481
"$veneer" serve --store "$tmp/store" --port $port --threads 32 --workers 1 --quiet > "$tmp/serve.log" 2>&1 &
pid=$!
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/healthz" >/dev/null && break; sleep 0.1; done
id="$(curl -s "http://127.0.0.1:$port/v1/models" | grep -oE '[0-9a-f]{32}' | head -1)"
base="http://127.0.0.1:$port/v1/models/$id"
curl -sf -o /dev/null "$base/lod.glb?ratio=0.5"   # materialize once

# writer: uploads distinct small models for the whole run (each builds on the worker)
(
  end=$((SECONDS + 2 * seconds))
  i=0
  while [ $SECONDS -lt $end ]; do
    i=$((i + 1))
    printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 %d\nf 1 2 3\nf 2 4 3\n' "$i" > "$tmp/up.obj"
    code="$(curl -s -o /dev/null -w '%{http_code}' -H 'Content-Type: application/octet-stream' \
            --data-binary @"$tmp/up.obj" "http://127.0.0.1:$port/v1/models")"
    echo "$code" >> "$tmp/uploads.txt"
    sleep 0.05
  done
) &
writer=$!

max_rss=0
sample_rss() {
  local kb
  kb="$(awk '/VmRSS/ {print $2}' /proc/$pid/status)"
  [ "$kb" -gt "$max_rss" ] && max_rss=$kb
  return 0
}
fail=0
run() {  # name url
  local out non2xx sockerr rps p99
  out="$(wrk -t2 -c64 -d"${seconds}s" --latency "$2")"
  sample_rss
  rps="$(awk '/Requests\/sec/ {print $2}' <<<"$out")"
  p99="$(awk '$1=="99%" {print $2}' <<<"$out")"
  non2xx="$(awk '/Non-2xx/ {print $NF}' <<<"$out")"
  sockerr="$(grep -c 'Socket errors' <<<"$out" || true)"
  printf '%-16s %10s req/s  p99 %8s  non-2xx %s  socket-error lines %s\n' "$1" "$rps" "$p99" "${non2xx:-0}" "$sockerr"
  if [ -n "$non2xx" ] || [ "$sockerr" != 0 ]; then fail=1; fi
}
run "batch GET" "$base/batches/0"
run "lod.glb cached" "$base/lod.glb?ratio=0.5"
wait $writer
sample_rss
uploads="$(wc -l < "$tmp/uploads.txt")"
bad_uploads="$(grep -vcE '^(200|202)$' "$tmp/uploads.txt" || true)"
fivexx="$(grep -cE '^5' "$tmp/uploads.txt" || true)"
printf 'uploads during the run: %d (%d not accepted, %d 5xx); server peak RSS %d MB (bound %d)\n' \
  "$uploads" "$bad_uploads" "$fivexx" $((max_rss / 1024)) "$rss_bound_mb"
# 503 queue_full is a 5xx by design when the queue is full; the writer uploads slower than a build
[ "$fivexx" = 0 ] || fail=1
[ $((max_rss / 1024)) -le "$rss_bound_mb" ] || fail=1
curl -sf "http://127.0.0.1:$port/healthz" >/dev/null || { echo "server down after the run" >&2; exit 1; }
exit $fail
