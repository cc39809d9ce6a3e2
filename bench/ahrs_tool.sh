#!/usr/bin/env bash
# Whole tool (issue 11): `maghead ahrs --input X --output Y` against the plain C++ peer bench/peer/vqf_csv.cpp
# (fgets + strtod, the VQF peer, printf of t and the quaternion) on the same ~1 M row CSV, RUNS runs each,
# alternating; medians of the CPU time (user + sys, /usr/bin/time: robust on a shared machine) and of the wall
# time, and the ratios of the medians.
#
# usage: bench/ahrs_tool.sh BUILD_DIR [RUNS]     (BUILD_DIR with apps/maghead/maghead and bench/peer/vqf_csv)
# The input: BROAD trial 02 (../shared/data/broad, CC BY 4.0) repeated 19 times (1,011,560 rows) with t_s
# continued, in maghead's column names, written once to $TMPDIR (default /tmp).
set -euo pipefail
build=${1:?usage: ahrs_tool.sh BUILD_DIR [RUNS]}
runs=${2:-5}
here=$(cd "$(dirname "$0")" && pwd)
trial=${MAGHEAD_SHARED_DIR:-$here/../../shared}/data/broad/02_undisturbed_slow_rotation_B.csv
maghead=$build/apps/maghead/maghead
peer=$build/bench/peer/vqf_csv
tmp=${TMPDIR:-/tmp}
input=$tmp/maghead_ahrs_bench_1m.csv
[[ -x $maghead && -x $peer ]] || { echo "ahrs_tool.sh: build maghead_app and vqf_csv in $build first" >&2; exit 2; }
[[ -r $trial ]] || { echo "ahrs_tool.sh: $trial not found" >&2; exit 2; }
if [[ ! -s $input ]]; then
  awk -F, 'BEGIN { OFS = ","; print "t_s,gx,gy,gz,ax,ay,az,mx,my,mz" }
    FNR == 1 { next }
    { if (FNR == 2 && NR > 2) base = last + dt; t = base + $1; dt = 0.0035; last = t
      printf "%.6f,%s,%s,%s,%s,%s,%s,%s,%s,%s\n", t, $2, $3, $4, $5, $6, $7, $8, $9, $10 }' \
    $(for _ in $(seq 19); do echo "$trial"; done) >"$input.part"
  mv "$input.part" "$input"
fi
echo "input: $input, $(($(wc -l <"$input") - 1)) rows, $(du -h "$input" | cut -f1)"

time_one() {  # prints "wall cpu" seconds of "$@" (cpu = user + sys)
  local f
  f=$(mktemp)
  /usr/bin/time -o "$f" -f "%e %U %S" "$@" >/dev/null
  awk '{ printf "%s %.2f\n", $1, $2 + $3 }' "$f"
  rm -f "$f"
}
median() { sort -g | awk '{ a[NR] = $1 } END { print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2 }'; }

m_wall=() m_cpu=() p_wall=() p_cpu=()
axes=(--sensor-axes x,-y,-z --declination-deg 0)  # BROAD: magnetic north
"$maghead" ahrs --input "$input" --output "$tmp/maghead_ahrs_bench_out.csv" "${axes[@]}" >/dev/null  # warm-up
"$peer" "$input" "$tmp/vqf_csv_bench_out.csv"
for ((i = 0; i < runs; ++i)); do
  read -r w c < <(time_one "$maghead" ahrs --input "$input" --output "$tmp/maghead_ahrs_bench_out.csv" "${axes[@]}")
  m_wall+=("$w") m_cpu+=("$c")
  read -r w c < <(time_one "$peer" "$input" "$tmp/vqf_csv_bench_out.csv")
  p_wall+=("$w") p_cpu+=("$c")
done
med() { printf '%s\n' "$@" | median; }
mc=$(med "${m_cpu[@]}") pc=$(med "${p_cpu[@]}") mw=$(med "${m_wall[@]}") pw=$(med "${p_wall[@]}")
echo "maghead ahrs: cpu median $mc s (${m_cpu[*]}), wall median $mw s"
echo "vqf_csv peer: cpu median $pc s (${p_cpu[*]}), wall median $pw s"
echo "peer / maghead: cpu $(echo "$pc / $mc" | bc -l | cut -c1-5), wall $(echo "$pw / $mw" | bc -l | cut -c1-5) (target >= 2)"
