#!/usr/bin/env bash
# Peer comparison bench (issue 3): decimate the shared models with other tools and with Veneer,
# score every result with `veneer eval` (the paper's RMS luminance metric), print a table and
# write it as Markdown. A bench script, not a test: nothing here is run by ctest or CI.
#
# usage: tests/bench/peer_bench.sh [options]
#   --models LIST   furniture | others | all (default) | comma-separated model names
#                   (GlamVelvetSofa,SheenChair,WickerChair,sofa_03,wooden_bookshelf_worn,
#                   painted_wooden_cabinet,painted_wooden_stool,spot,Duck,ToyCar,DamagedHelmet,
#                   SheenCloth)
#   --ratios LIST   face ratios, comma-separated (default 0.5,0.2,0.1)
#   --peers LIST    comma-separated subset of: gltfpack, gltfpack-sv-sp, meshlab, openmesh,
#                   openmesh-split, veneer, veneer-paper, veneer-drop (default: all)
#   --views N       eval cameras (default 10)          --size WxH   eval image size (default 800x600)
#   --out FILE      Markdown output (default docs/bench/peers.md, relative to the repository); the charts
#                   FILE-unlit.svg and FILE-lit.svg (FILE without .md) are drawn beside it
#   --build DIR     CMake build tree with cli/veneer and tests/bench/* (default build)
#   --models-dir D  the shared models (default ../shared/data/models beside the repository)
#   --work DIR      scratch directory for the decimated files (default: a new /tmp dir, kept)
#   --timeout S     per peer command (default 900 s)
#   --crease DEG    crease angle for the normals rebuilt on MeshLab's output (default 60)
#   --no-matched    skip the extra Veneer runs at the face counts where peers ended
#
# Needs (see docker/packages-bench.txt and web/package.json):
#   - cmake --build build -j2 --target veneer openmesh_peer ply_bridge
#     (tests/bench/CMakeLists.txt; built when VENEER_BUILD_BENCHMARKS is ON, the default)
#   - node + web/node_modules/gltfpack   (cd web && npm ci)
#   - meshlab, xvfb, xauth               (apt-get install -y --no-install-recommends ...)
#   - jq
# A peer that is missing or fails on one model gives a "failed: reason" row; the run goes on.
#
# Examples:
#   tests/bench/peer_bench.sh --models furniture --views 4 --size 400x300
#   tests/bench/peer_bench.sh --models spot,Duck --ratios 0.1 --peers gltfpack,meshlab
set -uo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BUILD=$ROOT/build
MODELS_DIR=$(cd "$ROOT/.." && pwd)/shared/data/models
OUT=docs/bench/peers.md
WORK=
MODEL_SET=all
RATIOS=0.5,0.2,0.1
PEERS=gltfpack,gltfpack-sv-sp,meshlab,openmesh,openmesh-split,veneer,veneer-paper,veneer-drop
VIEWS=10
SIZE=800x600
TIMEOUT=900
CREASE=60
MATCHED=1
VENEER_FOUT=; PEER_FOUTS=

die() { echo "peer_bench: $*" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --models) MODEL_SET=${2:?}; shift 2 ;;
    --ratios) RATIOS=${2:?}; shift 2 ;;
    --peers) PEERS=${2:?}; shift 2 ;;
    --views) VIEWS=${2:?}; shift 2 ;;
    --size) SIZE=${2:?}; shift 2 ;;
    --out) OUT=${2:?}; shift 2 ;;
    --build) BUILD=${2:?}; shift 2 ;;
    --models-dir) MODELS_DIR=${2:?}; shift 2 ;;
    --work) WORK=${2:?}; shift 2 ;;
    --timeout) TIMEOUT=${2:?}; shift 2 ;;
    --crease) CREASE=${2:?}; shift 2 ;;
    --no-matched) MATCHED=0; shift ;;
    -h|--help) sed -n '2,/^set -uo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument $1 (see --help)" ;;
  esac
done
case "$OUT" in /*) ;; *) OUT=$ROOT/$OUT ;; esac
case "$BUILD" in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
[ -n "$WORK" ] || WORK=$(mktemp -d /tmp/veneer-peer-bench.XXXXXX)
mkdir -p "$WORK" "$(dirname "$OUT")" || die "cannot create $WORK or $(dirname "$OUT")"
command -v jq >/dev/null || die "jq is required"

VENEER=$BUILD/cli/veneer
OMPEER=$BUILD/tests/bench/openmesh_peer
PLYBRIDGE=$BUILD/tests/bench/ply_bridge
GLTFPACK=$ROOT/web/node_modules/gltfpack/cli.js
[ -x "$VENEER" ] || die "$VENEER not found: cmake --build build -j2 --target veneer"
# Snapshot the binaries: a rebuild of the tree during a long run must not mix two versions in one
# table (eval included).
mkdir -p "$WORK/bin" || die "cannot create $WORK/bin"
VENEER_BUILT=$(date -u -r "$VENEER" +%Y-%m-%dT%H:%M:%SZ)
cp "$VENEER" "$WORK/bin/veneer" && VENEER=$WORK/bin/veneer || die "cannot copy $VENEER"
[ -x "$OMPEER" ] && cp "$OMPEER" "$WORK/bin/" && OMPEER=$WORK/bin/openmesh_peer
[ -x "$PLYBRIDGE" ] && cp "$PLYBRIDGE" "$WORK/bin/" && PLYBRIDGE=$WORK/bin/ply_bridge

# name | file under MODELS_DIR | base colour image for an OBJ without MTL | set
MODEL_TABLE="
GlamVelvetSofa|GlamVelvetSofa/glTF-Binary/GlamVelvetSofa.glb||furniture
SheenChair|SheenChair/glTF/SheenChair.gltf||furniture
WickerChair|WickerChair/glTF-Binary/WickerChair.glb||furniture
sofa_03|sofa_03/sofa_03_1k.gltf||furniture
wooden_bookshelf_worn|wooden_bookshelf_worn/wooden_bookshelf_worn_1k.gltf||furniture
painted_wooden_cabinet|painted_wooden_cabinet/painted_wooden_cabinet_1k.gltf||furniture
painted_wooden_stool|painted_wooden_stool/painted_wooden_stool_1k.gltf||furniture
spot|spot/spot_triangulated.obj|spot/spot_texture.png|others
Duck|Duck/glTF-Binary/Duck.glb||others
ToyCar|ToyCar/glTF/ToyCar.gltf||others
DamagedHelmet|DamagedHelmet/glTF/DamagedHelmet.gltf||others
SheenCloth|SheenCloth/glTF/SheenCloth.gltf||others
"

selected_models() {
  echo "$MODEL_TABLE" | while IFS='|' read -r name file tex set; do
    [ -n "$name" ] || continue
    case "$MODEL_SET" in
      all) echo "$name|$file|$tex" ;;
      furniture|others) [ "$set" = "$MODEL_SET" ] && echo "$name|$file|$tex" ;;
      *) case ",$MODEL_SET," in *",$name,"*) echo "$name|$file|$tex" ;; esac ;;
    esac
  done
}
has_peer() { case ",$PEERS," in *",$1,"*) return 0 ;; esac; return 1; }

# ---- tools and versions ----
GLTFPACK_OK=1; GLTFPACK_WHY=
if ! command -v node >/dev/null; then GLTFPACK_OK=0; GLTFPACK_WHY="node not installed"
elif [ ! -f "$GLTFPACK" ]; then GLTFPACK_OK=0; GLTFPACK_WHY="web/node_modules/gltfpack missing (cd web && npm ci)"; fi
GLTFPACK_VERSION=n/a; GLTFPACK_NPM=n/a; GLTFPACK_HELP=
if [ $GLTFPACK_OK = 1 ]; then
  GLTFPACK_VERSION=$(node "$GLTFPACK" -v 2>&1 | head -1)
  GLTFPACK_NPM=$(jq -r .version "$ROOT/web/node_modules/gltfpack/package.json" 2>/dev/null)
  GLTFPACK_HELP=$(node "$GLTFPACK" -h 2>&1)
fi
gp_has() { grep -q -- "^[[:space:]]*$1[: ]" <<<"$GLTFPACK_HELP"; }
GP_ATTR_FLAGS=
if [ $GLTFPACK_OK = 1 ]; then
  gp_has -sv && GP_ATTR_FLAGS="$GP_ATTR_FLAGS -sv"
  gp_has -sp && GP_ATTR_FLAGS="$GP_ATTR_FLAGS -sp"
fi
GP_ATTR_FLAGS=${GP_ATTR_FLAGS# }
GP_HAS_SA=no; [ $GLTFPACK_OK = 1 ] && gp_has -sa && GP_HAS_SA=yes

MESHLAB_OK=1; MESHLAB_WHY=
command -v meshlabserver >/dev/null || { MESHLAB_OK=0; MESHLAB_WHY="meshlabserver not installed (apt-get install meshlab)"; }
command -v xvfb-run >/dev/null || { MESHLAB_OK=0; MESHLAB_WHY="xvfb-run not installed (apt-get install xvfb xauth)"; }
[ -x "$PLYBRIDGE" ] || { MESHLAB_OK=0; MESHLAB_WHY="ply_bridge not built (cmake --build build -j2 --target ply_bridge)"; }
MESHLAB_VERSION=$(dpkg-query -W -f='${Version}' meshlab 2>/dev/null || echo n/a)

OM_OK=1; OM_WHY=
[ -x "$OMPEER" ] || { OM_OK=0; OM_WHY="openmesh_peer not built (cmake --build build -j2 --target openmesh_peer)"; }
OM_VERSION=n/a
[ $OM_OK = 1 ] && OM_VERSION="$("$OMPEER" --version 2>&1), Debian libopenmesh-dev $(dpkg-query -W -f='${Version}' libopenmesh-dev 2>/dev/null || echo '?')"

VENEER_SIMPLIFY=0
"$VENEER" simplify --help >/dev/null 2>&1 && VENEER_SIMPLIFY=1

git_revision() {  # read .git without running git
  local g=$ROOT/.git head ref sha
  [ -f "$g/HEAD" ] || { echo unknown; return; }
  head=$(cat "$g/HEAD")
  case "$head" in
    ref:*) ref=${head#ref: }
      if [ -f "$g/$ref" ]; then sha=$(cat "$g/$ref")
      else sha=$(awk -v r="$ref" '$2 == r { print $1 }' "$g/packed-refs" 2>/dev/null); fi
      echo "${sha:-unknown} (${ref#refs/heads/})" ;;
    *) echo "$head (detached)" ;;
  esac
}
VENEER_REV=$(git_revision)

# ---- helpers ----
COMMANDS_LOG=$WORK/commands.log
# The "## Notes" section of an existing output (dated notes written by hand between full runs) is
# carried over into every rewrite, so regenerating the tables never loses them.
NOTES_KEPT=$WORK/notes.md
: >"$NOTES_KEPT"
[ -f "$OUT" ] && awk '/^## Notes$/ { on = 1 } /^## Methods$/ { on = 0 } on' "$OUT" >"$NOTES_KEPT"
: >"$COMMANDS_LOG"
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }
show_cmd() { local s; s=$(printf '%q ' "$@"); s=${s% }; s=${s//$WORK/\$WORK}; s=${s//$MODELS_DIR/\$MODELS}; s=${s//$ROOT/\$REPO}; echo "$s"; }
# run LOG CMD...: runs with a timeout, appends stdout+stderr to LOG, records the command.
run() {
  local log=$1; shift
  show_cmd "$@" >>"$COMMANDS_LOG"
  echo "\$ $(show_cmd "$@")" >>"$log"
  timeout "$TIMEOUT" "$@" >>"$log" 2>&1
  local rc=$?
  [ $rc = 124 ] && echo "timed out after ${TIMEOUT}s" >>"$log"
  return $rc
}
# The last meaningful line of a log, fit for a table cell.
reason() {
  local r
  r=$(grep -v '^\$ ' "$1" 2>/dev/null | grep -v '^[[:space:]]*$' | tail -1 | cut -c1-140)
  r=${r//|//}
  r=${r//$WORK/\$WORK}
  echo "${r:-no output}"
}

ROWS=()
add_row() { ROWS+=("| $* |"); echo "| $* |"; }
HEADER="| model | ratio | method | faces in | target | faces out | seconds | RMS unlit | RMS lit |"
RULE="|---|---:|---|---:|---:|---:|---:|---:|---:|"

echo "peer_bench: work dir $WORK; views $VIEWS, size $SIZE; models $MODEL_SET; ratios $RATIOS"
echo "$HEADER"; echo "$RULE"

# peer PEER MODEL RATIO: sets P_OUT (GLB), P_SECONDS; returns non-zero with P_WHY on failure.
peer() {
  local p=$1 name=$2 r=$3 dir=$WORK/$2 log t0 t1
  P_OUT=$dir/$p-$r.glb; P_SECONDS=; P_WHY=; log=$dir/$p-$r.log; : >"$log"
  case $p in
    gltfpack|gltfpack-sv-sp)
      [ $GLTFPACK_OK = 1 ] || { P_WHY=$GLTFPACK_WHY; return 1; }
      local extra=()
      if [ $p = gltfpack-sv-sp ]; then
        [ -n "$GP_ATTR_FLAGS" ] || { P_WHY="this gltfpack has neither -sv nor -sp"; return 1; }
        read -r -a extra <<<"$GP_ATTR_FLAGS"
      fi
      t0=$(now); run "$log" node "$GLTFPACK" -i "$PEER_IN" -o "$P_OUT" -si "$r" -noq "${extra[@]}" || { P_WHY=$(reason "$log"); return 1; }
      t1=$(now) ;;
    meshlab)
      [ $MESHLAB_OK = 1 ] || { P_WHY=$MESHLAB_WHY; return 1; }
      [ -f "$dir/meshlab-in.ply" ] || { P_WHY="to-ply failed: $(cat "$dir/meshlab-in.why" 2>/dev/null)"; return 1; }
      local mlx=$dir/meshlab-$r.mlx ply=$dir/meshlab-$r.ply
      cat >"$mlx" <<EOF
<!DOCTYPE FilterScript>
<FilterScript>
 <filter name="Simplification: Quadric Edge Collapse Decimation (with texture)">
  <Param type="RichInt" value="$TARGET" name="TargetFaceNum"/>
  <Param type="RichFloat" value="0" name="TargetPerc"/>
  <Param type="RichFloat" value="0.3" name="QualityThr"/>
  <Param type="RichFloat" value="1" name="Extratcoordw"/>
  <Param type="RichBool" value="false" name="PreserveBoundary"/>
  <Param type="RichFloat" value="1" name="BoundaryWeight"/>
  <Param type="RichBool" value="true" name="OptimalPlacement"/>
  <Param type="RichBool" value="true" name="PreserveNormal"/>
  <Param type="RichBool" value="true" name="PlanarQuadric"/>
  <Param type="RichBool" value="false" name="Selected"/>
 </filter>
</FilterScript>
EOF
      rm -f "$ply"
      t0=$(now)
      # meshlabserver runs the script in the PLY's directory so it finds the TextureFile images.
      ( cd "$dir" && run "$log" xvfb-run -a meshlabserver -i "$dir/meshlab-in.ply" -o "$ply" -m wt fc -s "$mlx" ) \
        || { P_WHY="meshlabserver: $(reason "$log")"; return 1; }
      t1=$(now)
      [ -s "$ply" ] || { P_WHY="meshlabserver wrote no output: $(reason "$log")"; return 1; }
      run "$log" "$PLYBRIDGE" from-ply "$PEER_IN" "$ply" "$P_OUT" --crease "$CREASE" \
        || { P_WHY="from-ply: $(reason "$log")"; return 1; } ;;
    openmesh|openmesh-split)
      [ $OM_OK = 1 ] || { P_WHY=$OM_WHY; return 1; }
      local extra=(); [ $p = openmesh-split ] && extra=(--split-seams)
      t0=$(now); run "$log" "$OMPEER" "$PEER_IN" "$P_OUT" --ratio "$r" "${extra[@]}" || { P_WHY=$(reason "$log"); return 1; }
      t1=$(now) ;;
    veneer|veneer-paper|veneer-drop)
      [ $VENEER_SIMPLIFY = 1 ] || { P_WHY="not yet"; return 1; }
      local extra=(); [ $p = veneer-paper ] && extra=(--paper); [ $p = veneer-drop ] && extra=(--drop-parts-below 0.02)
      t0=$(now); run "$log" "$VENEER" simplify "$PEER_IN" "$P_OUT" --ratio "$r" "${extra[@]}" || { P_WHY=$(reason "$log"); return 1; }
      t1=$(now) ;;
    *) P_WHY="unknown peer"; return 1 ;;
  esac
  P_SECONDS=$(elapsed "$t0" "$t1")
  [ -s "$P_OUT" ] || { P_WHY="no output file"; return 1; }
}

# score CANDIDATE PREFIX: veneer eval against the model's original; sets FOUT, UNLIT, LIT or E_WHY.
score() {
  local ej=$2.eval.json log=$2.eval.log
  : >"$log"
  if ! run "$log" "$VENEER" eval "$SRC" "$1" --json --views "$VIEWS" --size "$SIZE" --mode both "${TEXARGS[@]}" \
      || ! sed -n '/^{/,$p' "$log" >"$ej" || ! jq -e . "$ej" >/dev/null 2>&1; then
    E_WHY=$(reason "$log"); return 1
  fi
  FOUT=$(jq -r '.candidate_triangles' "$ej")
  UNLIT=$(jq -r '.summary[] | select(.mode == "unlit") | .mean_rms' "$ej" | awk '{ printf "%.3f", $1 }')
  LIT=$(jq -r '.summary[] | select(.mode == "lit") | .mean_rms' "$ej" | awk '{ printf "%.3f", $1 }')
}

method_label() {
  case $1 in
    gltfpack) echo "gltfpack -si R -noq" ;;
    gltfpack-sv-sp) echo "gltfpack -si R -noq $GP_ATTR_FLAGS" ;;
    meshlab) echo "MeshLab QECD (with texture)" ;;
    openmesh) echo "OpenMesh ModQuadric (seams locked)" ;;
    openmesh-split) echo "OpenMesh ModQuadric (split seams)" ;;
    veneer) echo "veneer" ;;
    veneer-paper) echo "veneer --paper" ;;
    veneer-drop) echo "veneer --drop-parts-below 0.02" ;;
  esac
}

# The issue's quality rule per model and ratio: Veneer's default mode wins when, against every
# peer result, some Veneer result with at most the peer's face count (+1%) has lower unlit AND
# lower lit RMS. Veneer's results are its row at the target and its matched rows; `veneer --paper`,
# `veneer --drop-parts-below 0.02` (not the default mode) and the bridge round trip are not peers.
verdicts() {
  echo "## Verdict"
  echo
  echo "Veneer (default mode) against every peer, per model and ratio: **win** when each peer's result is"
  echo "beaten on both unlit and lit RMS by a Veneer result with at most the peer's face count (+1%): Veneer"
  echo "at the target, or Veneer run again at the peer's own face count (the \"matched\" rows)."
  echo
  echo "| model | ratio | Veneer at the target: faces, unlit / lit | verdict | peers not beaten (faces, unlit / lit) |"
  echo "|---|---:|---|---|---|"
  printf '%s\n' "${ROWS[@]}" | awk -F'|' '
    function trim(x) { gsub(/^[ \t]+|[ \t]+$/, "", x); return x }
    {
      m = trim($2); r = trim($3); meth = trim($4); f = trim($7); u = trim($9); l = trim($10)
      if (r == "1" || f !~ /^[0-9]+$/ || u !~ /^[0-9.]+$/ || l !~ /^[0-9.]+$/ || meth == "veneer --paper" || meth ~ /^veneer --drop-parts-below/) next
      k = m SUBSEP r
      if (!(k in seen)) { seen[k] = 1; order[++n] = k }
      if (meth == "veneer" || meth ~ /\(matched\)$/) {
        nv[k]++; vf[k, nv[k]] = f; vu[k, nv[k]] = u; vl[k, nv[k]] = l
        if (meth == "veneer") own[k] = f ", " u " / " l
      } else {
        np[k]++; pm[k, np[k]] = meth; pf[k, np[k]] = f; pu[k, np[k]] = u; pl[k, np[k]] = l
      }
    }
    END {
      wins = 0; cases = 0
      for (i = 1; i <= n; i++) {
        k = order[i]; split(k, mr, SUBSEP)
        if (!(k in own)) continue
        cases++; lost = ""
        for (j = 1; j <= np[k]; j++) {
          beaten = 0
          for (q = 1; q <= nv[k]; q++)
            if (vf[k, q] + 0 <= 1.01 * pf[k, j] && vu[k, q] + 0 < pu[k, j] + 0 && vl[k, q] + 0 < pl[k, j] + 0) beaten = 1
          if (!beaten) lost = lost (lost == "" ? "" : "; ") pm[k, j] " (" pf[k, j] ", " pu[k, j] " / " pl[k, j] ")"
        }
        if (lost == "") wins++
        printf "| %s | %s | %s | %s | %s |\n", mr[1], mr[2], own[k], (lost == "" ? "win" : "loses"), (lost == "" ? "-" : lost)
      }
      printf "\nVeneer wins %d of %d cases.\n", wins, cases
    }'
}

# ---- Markdown (rewritten after every model, so an interrupted run still leaves a table) ----
write_md() {
{
  echo "# Peer comparison bench"
  echo
  echo "Generated by \`tests/bench/peer_bench.sh\` (run $START to $END, UTC) on $(nproc) cores ($(lscpu 2>/dev/null | sed -n 's/^Model name:[[:space:]]*//p' | head -1))."
  echo "Invocation: \`tests/bench/peer_bench.sh --models $MODEL_SET --ratios $RATIOS --peers $PEERS --views $VIEWS --size $SIZE --timeout $TIMEOUT --crease $CREASE\`. Each peer command is killed after $TIMEOUT s (\"failed: timed out\")."
  echo
  echo "Each model is decimated to round(ratio x faces in) faces (\"target\") by each method and scored by"
  echo "\`veneer eval ORIGINAL RESULT --views $VIEWS --size $SIZE --mode both\`: mean over the views of the"
  echo "per-view RMS of Rec. 601 luma (0..255; 0 = identical), unlit (base colour only) and lit (one directional"
  echo "light), cameras framed on the original. \"faces out\" is the triangle count eval read from the result."
  echo "\"seconds\" is the wall time of the peer's own command (process start-up included: node for gltfpack,"
  echo "Xvfb + meshlabserver for MeshLab; the bench's own format conversions are not counted)."
  echo
  echo "## Charts"
  echo
  echo "The results below as small multiples (\`tests/bench/peer_plot.mjs\`): RMS against faces out, both on log"
  echo "scales, one panel per model; Veneer's default mode (at the target and at the peers' face counts) is the"
  echo "red line. Lower and further left is better."
  echo
  echo "![unlit RMS against faces out]($(basename "${OUT%.md}")-unlit.svg)"
  echo
  echo "![lit RMS against faces out]($(basename "${OUT%.md}")-lit.svg)"
  echo
  echo "## Versions"
  echo
  echo "- veneer: git $VENEER_REV (read from .git; the work tree may have had uncommitted changes), binaries from \`$(show_cmd "$BUILD")\` (cli/veneer built $VENEER_BUILT), copied to \`\$WORK/bin\` at the start"
  echo "- gltfpack: $GLTFPACK_VERSION (npm \`gltfpack\` $GLTFPACK_NPM, WebAssembly, run by node $(node --version 2>/dev/null || echo n/a)); simplification flags in its -h: -sv $(gp_has -sv && echo yes || echo no), -sp $(gp_has -sp && echo yes || echo no), -sa $GP_HAS_SA"
  echo "- MeshLab: Debian \`meshlab\` $MESHLAB_VERSION (meshlabserver), xvfb $(dpkg-query -W -f='${Version}' xvfb 2>/dev/null || echo n/a)"
  echo "- OpenMesh: $OM_VERSION"
  echo "- veneer simplify: $([ $VENEER_SIMPLIFY = 1 ] && echo "present" || echo "not yet (\`veneer simplify --help\` did not exit 0)")"
  echo
  echo "## Results"
  echo
  echo "$HEADER"
  echo "$RULE"
  printf '%s\n' "${ROWS[@]}"
  echo
  verdicts
  echo
  if [ -s "$NOTES_KEPT" ]; then cat "$NOTES_KEPT"; fi
  cat <<'EOF'
## Methods

- **gltfpack -si R -noq**: meshoptimizer's simplifier through gltfpack; `-noq` turns quantization off so
  only simplification changes the mesh. `-si` is a per-mesh ratio, and gltfpack's default error limit
  (`-se 0.01`, 1% of the mesh extent) often stops it well above the target: compare "faces out" with
  "target". gltfpack may also merge meshes and materials (no `-kn`/`-km`).
- **gltfpack ... -sv -sp**: the same with `-sv` (vertex attributes, i.e. UVs and normals, enter the error
  and are re-optimised) and `-sp` (permissive: collapses across attribute seams are allowed).
  `-sa` (aggressive/sloppy: ignore the error limit and reach the ratio regardless of quality) exists in
  this version but is not used: it smears textures.
- **MeshLab QECD (with texture)**: `xvfb-run -a meshlabserver -i IN.ply -o OUT.ply -m wt fc -s F.mlx`
  running "Simplification: Quadric Edge Collapse Decimation (with texture)" with TargetFaceNum = target
  and the GUI defaults for the other nine parameters (TargetPerc 0, QualityThr 0.3, Extratcoordw 1,
  PreserveBoundary false, BoundaryWeight 1, OptimalPlacement true, PreserveNormal true, PlanarQuadric
  true, Selected false; all ten must be listed or meshlabserver aborts). Debian's meshlabserver
  aborts on OBJ and does not read glTF, so `tests/bench/ply_bridge to-ply` writes a binary PLY:
  welded positions, per-wedge `texcoord` (first UV set, v flipped to MeshLab's convention),
  `texnumber` and an RGBA face colour that both carry the (part, material) group, and one
  `comment TextureFile` per group naming the group's base colour image (or its first other
  TEXCOORD_0 texture, or a 2x2 white PNG) written beside the PLY, so MeshLab opens it as a textured
  multi-texture mesh. The whole model is decimated at once (no per-material split, so no cracks
  between materials); material borders are texture-coordinate discontinuities for MeshLab.
  `ply_bridge from-ply` reads the result back, takes each face's group from its colour (MeshLab never
  changes a surviving face's colour) and rebuilds the GLB with the original materials, textures and
  parts. What MeshLab cannot carry: only one UV set (a second set, e.g. SheenChair's AO TEXCOORD_1, is
  filled with a copy of the first, so those maps are mis-mapped), no per-wedge normals (normals are
  rebuilt per corner with a crease angle, default 60 degrees, over faces of the same group), no vertex
  colours. The "no additional memory available!!!" line in MeshLab's log is a harmless message of its
  memory-limit check.
- **ply_bridge round trip, no decimation** (ratio 1, one row per model when MeshLab runs): `to-ply`
  then `from-ply` on the same PLY, without MeshLab. It shows what the bridge itself costs: unlit 0
  means UVs, materials and parts survive it exactly; the lit figure is the cost of the rebuilt
  crease-angle normals alone, to be subtracted in mind from the MeshLab rows.
- **OpenMesh ModQuadric (seams locked)**: `tests/bench/openmesh_peer IN OUT --ratio R`: OpenMesh 9.0
  `DecimaterT` + `ModQuadricT` (no error bound) + `decimate_to_faces(0, target)`; read and written
  with Veneer's importer/exporter. One OpenMesh vertex per welded position. UVs are not stored on
  halfedges (OpenMesh's `collapse()` scrambles halfedge texcoords): every face keeps its corners as
  (vertex, Veneer wedge) in a face property, and a small binary module rewrites the corners of the
  faces around v0 after each halfedge collapse v0 -> v1. Seam vertices (more than one wedge, or more
  than one material/part) are locked with OpenMesh's own `status().set_locked()`, so they are never
  removed (they can be the kept vertex). The result is UV-exact (original wedges reused, original
  normals kept) but the seam vertices can never go: on seam-heavy models it stops above the target.
  Neither OpenMesh variant constrains open borders: `ModQuadricT` has no boundary term, so the border
  of an open sheet retracts along itself (ToyCar's ground cloth shrinks to a spike at 20%, hence its
  RMS above 30 in the seams-locked rows); locking border vertices too would be a further variant.
- **OpenMesh ModQuadric (split seams)**: `openmesh_peer ... --split-seams`: one OpenMesh vertex per
  (wedge, part, material), as a GPU sees the mesh. Seams and material borders become mesh borders,
  nothing is locked, stock boundary rules apply. It reaches the target, but both sides of a seam are
  decimated independently, so cracks open along seams (visible as coverage difference and high RMS).
- **veneer / veneer --paper**: `veneer simplify IN OUT --ratio R [--paper]` ("not yet" until the
  command exists).
- **veneer --drop-parts-below 0.02**: the default mode asked to delete parts smaller than 2% of the
  diagonal when that is the cheapest change (screws, chain links). Shown for comparison; the verdict
  is the default mode's, which keeps every part.
- **veneer --faces N (matched)**: `veneer simplify IN OUT --faces N`, run once more for every face count
  N at which a peer ended more than 1% away from Veneer's own result (a peer that stops above the
  target, or goes below it), so the verdict compares at the same face count (`--no-matched` skips).

All methods read the same input file; spot's OBJ is first converted with
`veneer convert spot_triangulated.obj input.glb --texture spot_texture.png` (gltfpack reads only glTF),
and eval compares against the original OBJ with `--texture spot_texture.png`.
EOF
  echo
  echo "## Exact commands"
  echo
  echo "\`\$REPO\` is the repository, \`\$MODELS\` the shared models, \`\$WORK\` the scratch directory (\`$WORK\` for this run)."
  echo
  echo "<details><summary>all $(wc -l <"$COMMANDS_LOG") commands of this run</summary>"
  echo
  echo '```'
  cat "$COMMANDS_LOG"
  echo '```'
  echo
  echo "</details>"
} >"$OUT"
# the charts beside the Markdown; a chart that cannot be drawn leaves the table as it is
node "$ROOT/tests/bench/peer_plot.mjs" "$OUT" "${OUT%.md}-unlit.svg" >/dev/null || echo "peer_bench: the unlit chart failed" >&2
node "$ROOT/tests/bench/peer_plot.mjs" "$OUT" "${OUT%.md}-lit.svg" --lit >/dev/null || echo "peer_bench: the lit chart failed" >&2
}

START=$(date -u +%Y-%m-%dT%H:%M:%SZ)
IFS=',' read -r -a RATIO_LIST <<<"$RATIOS"
IFS=',' read -r -a PEER_LIST <<<"$PEERS"
MODEL_LINES=$(selected_models)
[ -n "$MODEL_LINES" ] || die "no model matches --models $MODEL_SET"

while IFS='|' read -r NAME FILE TEX; do
  SRC=$MODELS_DIR/$FILE
  DIR=$WORK/$NAME; mkdir -p "$DIR"
  TEXARGS=(); [ -n "$TEX" ] && TEXARGS=(--texture "$MODELS_DIR/$TEX")
  if [ ! -f "$SRC" ]; then
    for r in "${RATIO_LIST[@]}"; do add_row "$NAME | $r | all | - | - | failed: $FILE missing | - | - | -"; done
    continue
  fi
  FACES_IN=$("$VENEER" inspect "$SRC" --json 2>/dev/null | jq -r '.triangles // empty')
  [ -n "$FACES_IN" ] || FACES_IN="?"
  # Every peer reads the same file; an OBJ is turned into a GLB first (gltfpack reads only glTF).
  PEER_IN=$SRC
  case "$SRC" in
    *.obj|*.OBJ)
      PEER_IN=$DIR/input.glb
      run "$DIR/convert.log" "$VENEER" convert "$SRC" "$PEER_IN" "${TEXARGS[@]}" || PEER_IN=
      ;;
  esac
  if [ -z "$PEER_IN" ]; then
    for r in "${RATIO_LIST[@]}"; do add_row "$NAME | $r | all | $FACES_IN | - | failed: veneer convert: $(reason "$DIR/convert.log") | - | - | -"; done
    continue
  fi
  if has_peer meshlab && [ $MESHLAB_OK = 1 ]; then
    rm -f "$DIR/meshlab-in.ply"
    run "$DIR/to-ply.log" "$PLYBRIDGE" to-ply "$PEER_IN" "$DIR/meshlab-in.ply" || { rm -f "$DIR/meshlab-in.ply"; reason "$DIR/to-ply.log" >"$DIR/meshlab-in.why"; }
    # Calibration: what the PLY bridge alone costs (no MeshLab, no decimation): UVs and materials
    # should round-trip exactly (unlit 0); lit shows the cost of the rebuilt normals.
    label="ply_bridge round trip, no decimation"
    if [ ! -f "$DIR/meshlab-in.ply" ]; then
      add_row "$NAME | 1 | $label | $FACES_IN | $FACES_IN | failed: to-ply: $(cat "$DIR/meshlab-in.why") | - | - | -"
    elif ! run "$DIR/roundtrip.log" "$PLYBRIDGE" from-ply "$PEER_IN" "$DIR/meshlab-in.ply" "$DIR/roundtrip.glb" --crease "$CREASE"; then
      add_row "$NAME | 1 | $label | $FACES_IN | $FACES_IN | failed: from-ply: $(reason "$DIR/roundtrip.log") | - | - | -"
    elif ! score "$DIR/roundtrip.glb" "$DIR/roundtrip"; then
      add_row "$NAME | 1 | $label | $FACES_IN | $FACES_IN | failed: eval: $E_WHY | - | - | -"
    else
      add_row "$NAME | 1 | $label | $FACES_IN | $FACES_IN | $FOUT | - | $UNLIT | $LIT"
    fi
  fi
  for r in "${RATIO_LIST[@]}"; do
    TARGET=?
    [ "$FACES_IN" != "?" ] && TARGET=$(awk -v n="$FACES_IN" -v r="$r" 'BEGIN { t = int(n * r + 0.5); print (t < 1 ? 1 : t) }')
    for p in "${PEER_LIST[@]}"; do
      label=$(method_label "$p")
      [ -n "$label" ] || die "unknown peer $p"
      if ! peer "$p" "$NAME" "$r"; then
        add_row "$NAME | $r | $label | $FACES_IN | $TARGET | failed: $P_WHY | - | - | -"
        continue
      fi
      if ! score "$P_OUT" "$DIR/$p-$r"; then
        add_row "$NAME | $r | $label | $FACES_IN | $TARGET | failed: eval: $E_WHY | $P_SECONDS | - | -"
        continue
      fi
      add_row "$NAME | $r | $label | $FACES_IN | $TARGET | $FOUT | $P_SECONDS | $UNLIT | $LIT"
      [ "$p" = veneer ] && VENEER_FOUT=$FOUT
      case $p in veneer|veneer-paper|veneer-drop) ;; *) PEER_FOUTS="$PEER_FOUTS $FOUT" ;; esac
    done
    # Veneer again at each face count a peer ended at more than 1% away from Veneer's own (the
    # issue compares at the same or a lower face count, and a peer that stops above the target or
    # below it is compared with Veneer at its own count too)
    if [ $MATCHED = 1 ] && has_peer veneer && [ -n "${VENEER_FOUT:-}" ]; then
      for f in $(printf '%s\n' $PEER_FOUTS | sort -un); do
        awk -v a="$f" -v b="$VENEER_FOUT" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d > 0.01 * b) }' || continue
        label="veneer --faces $f (matched)"
        log=$DIR/veneer-matched-$f.log; out=$DIR/veneer-matched-$f.glb; : >"$log"
        t0=$(now)
        if ! run "$log" "$VENEER" simplify "$PEER_IN" "$out" --faces "$f"; then
          add_row "$NAME | $r | $label | $FACES_IN | $f | failed: $(reason "$log") | - | - | -"; continue
        fi
        t1=$(now)
        if ! score "$out" "$DIR/veneer-matched-$f"; then
          add_row "$NAME | $r | $label | $FACES_IN | $f | failed: eval: $E_WHY | $(elapsed "$t0" "$t1") | - | -"; continue
        fi
        add_row "$NAME | $r | $label | $FACES_IN | $f | $FOUT | $(elapsed "$t0" "$t1") | $UNLIT | $LIT"
      done
    fi
    VENEER_FOUT=; PEER_FOUTS=
  done
  END="(running)"; write_md
done <<<"$MODEL_LINES"
END=$(date -u +%Y-%m-%dT%H:%M:%SZ)

write_md

echo
echo "peer_bench: wrote $OUT (work files in $WORK)"
echo
sed -n '/^## Results/,/^## Methods/p' "$OUT" | sed '$d'
