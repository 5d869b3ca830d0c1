#!/usr/bin/env bash
# The PTZ driver as a process against fake_reolink on 127.0.0.1 (issue 34's 9 counts/deg camera: 200 ms, 1.3 deg/s
# per level, a 0.9 s coast that brakes and creeps): ptz_calibrate over HTTP RUNS times (the coast it measures),
# then ptz_driver sweeping 8 deg/s for SECONDS, its CPU share of one core from /proc/<pid>/stat (utime + stime).
#   source scripts/env.sh && scripts/bench/bench_ptz_node.sh [RUNS=3] [SECONDS=60]
set -euo pipefail
runs="${1:-3}" seconds="${2:-60}"
work="$(mktemp -d)"
trap 'kill $(jobs -p) $(cat "$work"/fake.pid 2>/dev/null) 2>/dev/null; wait 2>/dev/null; rm -rf "$work"' EXIT
printf 'username: admin\npassword: bench\n' > "$work/creds.yaml" && chmod 600 "$work/creds.yaml"
axis=(--counts-per-degree 9 --latency 0.2 --coast-time 0.9 --coast-shape fast --speed-per-level 1.3)
start_fake() {  # a fresh camera at pan 177.5 deg; prints its URL (a subshell runs it: its pid goes to fake.pid)
  "$SEGAME_INSTALL/segame_sim/lib/segame_sim/fake_reolink" --credentials-file "$work/creds.yaml" "${axis[@]}" \
    --request-log "$work/requests.log" > "$work/fake.out" 2>&1 &
  echo $! > "$work/fake.pid"
  for _ in $(seq 200); do
    url="$(grep -o 'listening on [^ ]*' "$work/fake.out" | awk '{print $3}')" && [ -n "$url" ] && break
    sleep 0.1
  done
  echo "$url"
}
echo "load $(cut -d' ' -f1-3 /proc/loadavg)"
for k in $(seq "$runs"); do
  url="$(start_fake)"
  ptz_calibrate --camera-id bench --address "$url" --credentials-file "$work/creds.yaml" --out "$work/cal.json" \
    > "$work/cal.log" 2>&1 || { cat "$work/cal.log"; exit 1; }
  python - "$work/cal.json" "$k" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
shape = f"exp(-{c['coast_decay']:.2f} s)" if c["coast_decay"] else f"(1-s)^{c['coast_exponent']:.2f}"
print(f"ptz_calibrate run {sys.argv[2]}: coast {shape} over {min(c['coast_duration']):.3f}-"
      f"{max(c['coast_duration']):.3f} s (fake: exp(-4 s) over 0.9 s), latency {c['latency']:.3f} s, "
      f"{len(c['levels'])} levels")
PY
  kill "$(cat "$work/fake.pid")"
done
url="$(start_fake)"
cat > "$work/driver.yaml" <<YAML
ptz_driver:
  ros__parameters:
    camera_id: bench
    address: "$url"
    credentials_file: "$work/creds.yaml"
    calibration_file: "$work/cal.json"
    schedule_source: parameters
    home_heading: 3.1416  # camera pan 180 deg looks along map heading 0: the sweep lies mid-range
    schedule.psi0: 0.0
    schedule.half_sweep: 0.8727
    schedule.period: 25.0
YAML
ptz_driver --ros-args --params-file "$work/driver.yaml" > "$work/driver.log" 2>&1 &
pid=$!
sleep 10  # connected and on the sweep
ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
before="$(ticks $pid)" t0="$(date +%s.%N)"
sleep "$seconds"
after="$(ticks $pid)" t1="$(date +%s.%N)"
hz="$(getconf CLK_TCK)"
# the driver's control ticks: its position reads in the camera's request log (one per tick), in the window
reads="$(awk -v a="$t0" -v b="$t1" '$1 >= a && $1 <= b && /GetPtzCurPos/' "$work/requests.log" | wc -l)"
python -c "cpu = ($after - $before) / $hz; print(f'ptz_driver: {100 * cpu / ($t1 - $t0):.1f} % of a core over {$t1 - $t0:.0f} s, '
           f'{$reads} ticks ({$reads / ($t1 - $t0):.1f} Hz), {1e3 * cpu / max($reads, 1):.1f} ms CPU per tick')"
echo "load $(cut -d' ' -f1-3 /proc/loadavg)"
