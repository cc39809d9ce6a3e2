#!/usr/bin/env bash
# The fault-injection lane (issue 15): every maghead command that reads or writes a file or a stream, run under
# fault_shim.so with reads and writes failing at chosen byte offsets. What must hold, whatever the offset:
#   - a failed write (stdout or --output) or a failed read ends the command with exit 2 and the OS reason on
#     stderr ("cannot write ...", "cannot read ..."); never exit 0 with lost output;
#   - no run, failed or not, prints a non-finite number (nan, inf) as a result;
#   - without a fault the shim is transparent (exit 0).
# Usage: every_command.sh MAGHEAD FAULT_SHIM   (CTest passes both; exit 0 = all cases held)
set -u
maghead=$1
shim=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0

# ---- inputs, generated here (no data files needed) ----
# A tumbling sensor in a 48 uT field with 68 deg dip: magnetometer, accelerometer and gyro, 285.7 Hz, 3000 rows.
awk 'BEGIN {
  srand(7); pi = 3.14159265358979; F = 48; dip = 68 * pi / 180; Hn = F * cos(dip); Vd = F * sin(dip);
  print "t_s,gx,gy,gz,ax,ay,az,mx,my,mz";
  for (i = 0; i < 3000; ++i) {
    t = i * 0.0035; yaw = 0.9 * t; roll = 0.6 * sin(0.7 * t); pitch = 0.5 * sin(0.45 * t);
    cr = cos(roll); sr = sin(roll); cp = cos(pitch); sp = sin(pitch); cy = cos(yaw); sy = sin(yaw);
    # C_b_n = R1(roll) R2(pitch) R3(yaw) (Groves 2.22), applied to m_n = (Hn, 0, Vd) and f_n = (0, 0, -9.81)
    mx = cp * cy * Hn - sp * Vd;
    my = (sr * sp * cy - cr * sy) * Hn + sr * cp * Vd;
    mz = (cr * sp * cy + sr * sy) * Hn + cr * cp * Vd;
    ax = 9.81 * sp; ay = -9.81 * sr * cp; az = -9.81 * cr * cp;
    printf "%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f\n", t, 0.6 * 0.7 * cos(0.7 * t), 0.5 * 0.45 * cos(0.45 * t), 0.9, ax, ay, az, mx + 0.05 * (rand() - 0.5), my, mz;
  }
}' >"$work/log.csv"
awk 'BEGIN { print "date,lat_deg,lon_deg,height_km"; for (i = 0; i < 400; ++i) printf "2026-06-%02d,%.2f,%.2f,0.1\n", 1 + i % 28, -80 + 0.4 * i, -170 + 0.85 * i }' >"$work/points.csv"
cat >"$work/scenario.json" <<'EOF'
{"attitude_deg": {"roll": 4.1, "pitch": -6.15, "yaw": 30},
 "earth_field": {"magnitude_uT": 50, "declination_deg": 10.3, "dip_deg": 70},
 "hard_iron_body_uT": [-1, -0.5, 1]}
EOF
cat >"$work/budget.json" <<'EOF'
{"attitude_deg": {"roll": 4.1, "pitch": -6.15, "yaw": 30},
 "earth_field": {"magnitude_uT": 50, "declination_deg": 10.3, "dip_deg": 70},
 "hard_iron_body_uT": [-1, -0.5, 1],
 "sigma": {"roll_deg": 0.1, "pitch_deg": 0.1, "declination_deg": 0.3, "hard_iron_uT": 0.5, "noise_uT": 0.1}}
EOF

failures=0
cases=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# run NAME EXPECT ENV... -- ARGS...: runs maghead under the shim; EXPECT is the exit code, or "io" for exit 2 with
# "cannot write"/"cannot read" on stderr. Standard output goes to $work/out, stderr to $work/err.
run() {
  local name=$1 expect=$2
  shift 2
  local env=()
  while [ "$1" != "--" ]; do env+=("$1"); shift; done
  shift
  cases=$((cases + 1))
  env LD_PRELOAD="$shim" "${env[@]}" "$maghead" "$@" >"$work/out" 2>"$work/err" </dev/null
  local code=$?
  if [ "$expect" = io ]; then
    if [ $code -ne 2 ] || ! grep -q -E 'cannot (write|read)' "$work/err"; then
      fail "$name: expected exit 2 with an I/O error, got $code: $(head -c 300 "$work/err")"
    fi
  elif [ $code -ne "$expect" ]; then
    fail "$name: expected exit $expect, got $code: $(head -c 300 "$work/err")"
  fi
  # No non-finite number printed as a result, in any output file of the run.
  if grep -q -i -E '(^|[ ,:\[])[-+]?(nan|inf|infinity)([ ,\]}]|$)' "$work/out" "$work"/o.* 2>/dev/null; then
    fail "$name: a non-finite value was printed: $(grep -i -m1 -E 'nan|inf' "$work/out" "$work"/o.* | head -c 200)"
  fi
  rm -f "$work"/o.*
}

have_ahrs=0
"$maghead" --help 2>&1 | grep -q -E '^ +ahrs' && have_ahrs=1

# Each command: its arguments writing to standard output, and the input file it reads (if any).
commands=(
  "example"
  "example --json"
  "scenario $work/scenario.json"
  "budget $work/budget.json"
  "budget $work/budget.json --json --monte-carlo 2000 --seed 1"
  "field --lat 52.5 --lon 13.3 --date 2026-06-21"
  "field --lat 52.5 --lon 13.3 --date 2026-06-21 --json"
  "field --input $work/points.csv"
  "grid --lat-range -90:90:5 --lon-range -180:180:5 --date 2026.5"
  "heading --input $work/log.csv --declination-deg 5"
  "heading --input $work/log.csv --declination-deg 5 --threads 1"
  "calibrate --input $work/log.csv --model sphere --json"
)
[ $have_ahrs = 1 ] && commands+=("ahrs --input $work/log.csv --declination-deg 5")

for c in "${commands[@]}"; do
  # shellcheck disable=SC2086
  run "$c (no fault)" 0 -- $c
  size=$(stat -c %s "$work/out")
  for at in 0 100 4096 70000; do
    [ "$at" -lt "$size" ] || continue  # a failure past the end of the output is never met
    # shellcheck disable=SC2086
    run "$c (stdout fails at byte $at)" io FAULT_WRITE_AT=$at FAULT_WRITE_FD=1 FAULT_ERRNO=ENOSPC -- $c
  done
  # The same through a closed standard output (EBADF from the first write).
  cases=$((cases + 1))
  # shellcheck disable=SC2086
  "$maghead" $c >&- 2>"$work/err" </dev/null
  code=$?
  { [ $code -eq 2 ] && grep -q 'cannot write' "$work/err"; } || fail "$c (stdout closed): exit $code: $(head -c 200 "$work/err")"
done

# Reads failing part-way through each input file (offsets inside the header, the first chunk, later chunks; only
# offsets inside the file, where the failure is certain to be met).
read_cases=(
  "$work/log.csv|heading --input $work/log.csv --declination-deg 5"
  "$work/log.csv|heading --input $work/log.csv --declination-deg 5 --threads 1"
  "$work/log.csv|calibrate --input $work/log.csv --model sphere --json"
  "$work/points.csv|field --input $work/points.csv"
  "$work/scenario.json|scenario $work/scenario.json"
  "$work/budget.json|budget $work/budget.json"
)
[ $have_ahrs = 1 ] && read_cases+=("$work/log.csv|ahrs --input $work/log.csv --declination-deg 5")
for rc in "${read_cases[@]}"; do
  file=${rc%%|*}
  c=${rc#*|}
  size=$(stat -c %s "$file")
  for at in 0 10 5000 100000; do
    [ "$at" -lt "$size" ] || continue
    # shellcheck disable=SC2086
    run "$c (reads fail at byte $at)" io FAULT_READ_AT=$at FAULT_ERRNO=EIO -- $c
  done
done

# --output FILE: writes failing on the output file (any descriptor but stderr) part-way through.
out_cases=(
  "csv|heading --input $work/log.csv --declination-deg 5 --output $work/o.csv"
  "csv|field --input $work/points.csv --output $work/o.csv"
  "json|calibrate --input $work/log.csv --model sphere --output $work/o.json"
)
[ $have_ahrs = 1 ] && out_cases+=("csv|ahrs --input $work/log.csv --declination-deg 5 --output $work/o.csv")
for oc in "${out_cases[@]}"; do
  ext=${oc%%|*}
  c=${oc#*|}
  # shellcheck disable=SC2086
  env "$maghead" $c >/dev/null 2>&1
  size=$(stat -c %s "$work/o.$ext" 2>/dev/null || echo 0)
  rm -f "$work"/o.*
  [ "$size" -gt 0 ] || fail "$c: wrote no output file without a fault"
  for at in 0 100 70000; do
    [ "$at" -lt "$size" ] || continue
    # shellcheck disable=SC2086
    run "$c (file writes fail at byte $at)" io FAULT_WRITE_AT=$at FAULT_ERRNO=ENOSPC -- $c
  done
done

echo "fault lane: $cases cases, $failures failed"
[ $failures -eq 0 ]
