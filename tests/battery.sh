#!/usr/bin/env bash
# The battery of bad, extreme and interrupted runs (docs/stages/*.md, "Errors"), as a script
# CTest runs (test `battery`): each case runs the real binary and checks the contract. An input
# error exits 2 with one line on stderr naming the file or key and the problem, and leaves no
# output. A failed write exits 1 with one line naming the file and the cause, and leaves no
# staged file. Inputs are made here from the site stage's rasters: corrupt, truncated and
# text-as-GeoTIFF rasters, a CRS in degrees, absurd numbers (1e308, 1e-300, 1e999), JSON nested
# 100000 deep, $include cycles, duplicate sweep labels, unknown placeholders, particles of
# another terrain, a GeoJSON in degrees holding projected numbers, and a full disk as a
# file-size limit. The kill-and-resume cases are C++ tests (runout_kill_test.cpp and others),
# which compare the particles bit for bit.
#   tests/battery.sh RUNOUT_BINARY SCRATCH_FOLDER
set -uo pipefail
runout=$1
work=$2
materials=$(cd "$(dirname "$0")/.." && pwd)/data/materials/shenzhen_landfill.json
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
failures=0
cases=0

# expect EXIT FRAGMENT OUTPUT -- COMMAND...: the command exits EXIT with exactly one line on
# stderr that holds FRAGMENT, and OUTPUT (a folder or file) does not exist afterwards.
expect() {
  local exit_wanted=$1 fragment=$2 output=$3
  shift 4
  cases=$((cases + 1))
  rm -rf "$output"
  "$@" > stdout.txt 2> stderr.txt
  local got=$?
  local lines
  lines=$(wc -l < stderr.txt)
  local why=""
  [[ $got -eq $exit_wanted ]] || why="exit $got, wanted $exit_wanted"
  [[ -z $why && $lines -ne 1 ]] && why="$lines lines on stderr"
  [[ -z $why ]] && ! grep -qF -- "$fragment" stderr.txt && why="no '$fragment' in the message"
  [[ -z $why && -e $output ]] && why="$output was left behind"
  if [[ -n $why ]]; then
    failures=$((failures + 1))
    echo "FAIL: $* -> $why"
    sed 's/^/    /' stderr.txt | head -5
  fi
}

# Inputs that work, at the coarsest (the site at 50 m, particles at 50 m).
"$runout" site --cell-size-m 50 -o site > /dev/null 2>&1 || { echo "setup: site failed"; exit 1; }
"$runout" terrain --dem site/bedrock.tif --tolerance-m 2 -o terrain > /dev/null 2>&1 || { echo "setup: terrain failed"; exit 1; }
table="[$(cat "$materials")]"
"$runout" fill --terrain terrain/terrain.h5 --thickness site/fill_thickness.tif --dx-m 50 --materials "$table" -o fill > /dev/null 2>&1 ||
  { echo "setup: fill failed"; exit 1; }
"$runout" terrain --dem site/bedrock.tif --tolerance-m 2 --target-epsg 32650 -o terrain_utm50 > /dev/null 2>&1 ||
  { echo "setup: terrain in UTM 50N failed"; exit 1; }
printf '{"particles": "fill/particles.h5", "terrain": "terrain/terrain.h5", "end_time_s": 1.0}\n' > simulate.json
sed 's|terrain/terrain.h5|terrain_utm50/terrain.h5|' simulate.json > simulate_other_terrain.json

# Rasters that are not what they claim.
printf 'not a raster' > text.tif
head -c 600 site/bedrock.tif > truncated.tif
cp site/bedrock.tif corrupt.tif && dd if=/dev/zero of=corrupt.tif bs=1 seek=8 count=400 conv=notrunc 2> /dev/null
expect 2 "dem 'text.tif': not a raster" out -- "$runout" terrain --dem text.tif -o out
expect 2 "dem 'truncated.tif': cannot read band 1" out -- "$runout" terrain --dem truncated.tif -o out
expect 2 "dem 'corrupt.tif': not a raster" out -- "$runout" terrain --dem corrupt.tif -o out
expect 2 "dem 'missing.tif'" out -- "$runout" terrain --dem missing.tif -o out
# Units and CRS.
expect 2 "EPSG:4326 'WGS 84' is in degrees" out -- "$runout" terrain --dem site/bedrock.tif --target-epsg 4326 -o out
expect 2 "particles 'fill/particles.h5'" out -- "$runout" simulate -c simulate_other_terrain.json -o out
# Absurd numbers.
expect 2 "wider than the source's plan extent" out -- "$runout" fill --terrain terrain/terrain.h5 --thickness site/fill_thickness.tif \
  --dx-m 1e308 --materials "$table" -o out
expect 2 "/end_time_s: 1e+308 s" out -- "$runout" simulate -c simulate.json --set end_time_s=1e308 -o out
expect 2 "more than 1e+09 can finish" out -- "$runout" simulate -c simulate.json --set cfl=1e-300 -o out
expect 2 "'1e999' is not a finite number" out -- "$runout" simulate -c simulate.json --set end_time_s=1e999 -o out
expect 2 "at most 1e+05" out -- "$runout" simulate -c simulate.json --set snapshot_interval_s=1e-9 -o out
expect 2 "/domain_min_m: -1e+308 m lies more than 1000 km from the local origin" out -- "$runout" simulate -c simulate.json --set 'domain_min_m=[-1e308,-1e308,-1e308]' \
  --set 'domain_max_m=[1e308,1e308,1e308]' -o out
expect 2 "tolerance_m" out -- "$runout" terrain --dem site/bedrock.tif --tolerance-m -1 -o out

# Pipelines: deep nesting, overflow, include cycles, duplicate labels, unknown placeholders.
head -c 100000 /dev/zero | tr '\0' '[' > deep.json
expect 2 "'deep.json': nested deeper than" run -- "$runout" pipeline validate deep.json
printf '{"name": "x", "output": "run", "stages": [{"name": "site", "stage": "site", "options": {"cell_size_m": 1e999}}]}\n' > overflow.json
expect 2 "'overflow.json'" run -- "$runout" pipeline validate overflow.json
printf '{"$include": "cycle_b.json"}\n' > cycle_a.json
printf '{"$include": "cycle_a.json"}\n' > cycle_b.json
printf '{"name": "x", "output": "run", "stages": [{"name": "site", "stage": "site", "options": {"$include": "cycle_a.json"}}]}\n' > cycle.json
expect 2 "cycle" run -- "$runout" pipeline validate cycle.json
cat > labels.json <<JSON
{"name": "x", "output": "run", "stages": [
  {"name": "site", "stage": "site", "options": {"cell_size_m": 50}},
  {"name": "sweep", "stage": "sweep", "options": {"stages": ["site"], "cases": [
     {"label": "a", "set": {"site.cell_size_m": 40}}, {"label": "a", "set": {"site.cell_size_m": 60}}]}}]}
JSON
expect 2 "label" run -- "$runout" pipeline validate labels.json
printf '{"name": "x", "output": "run", "stages": [{"name": "terrain", "stage": "terrain", "options": {"dem": "{nowhere}/bedrock.tif"}}]}\n' > placeholder.json
expect 2 "{nowhere}" run -- "$runout" pipeline validate placeholder.json
expect 2 "nested deeper than" run -- "$runout" pipeline validate labels.json --set "site.cell_size_m=$(head -c 1000 /dev/zero | tr '\0' '[')"

# A GeoJSON in degrees (no crs member) holding UTM numbers.
sed -e '/"crs"/d' site/deposit_outline_reconstructed.geojson > no_crs.geojson
expect 2 "no_crs.geojson" out -- "$runout" fill --terrain terrain/terrain.h5 --thickness site/fill_thickness.tif --dx-m 50 --materials "$table" \
  --source-polygon no_crs.geojson -o out

# A full disk, as a file-size limit of 8 kB (every write beyond it fails with EFBIG).
cases=$((cases + 1))
(trap '' XFSZ; ulimit -f 8; exec "$runout" terrain --dem site/bedrock.tif --tolerance-m 2 -o full) > stdout.txt 2> stderr.txt
got=$?
if [[ $got -ne 1 ]] || ! grep -q "cannot write it (File too large)" stderr.txt || [[ $(grep -c "error\|failed" stderr.txt) -ne 1 ]] ||
   [[ -n $(find full -name '*partial*' 2> /dev/null) ]]; then
  failures=$((failures + 1))
  echo "FAIL: terrain under an 8 kB file-size limit -> exit $got"
  sed 's/^/    /' stderr.txt | head -5
fi

echo "battery: $cases cases, $failures failed"
[[ $failures -eq 0 ]]
