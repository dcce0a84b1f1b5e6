#!/usr/bin/env bash
# bench/sim_sweep.sh [BUILD_DIR] [OUT_DIR]: range/bearing accuracy on 16 varied simulated flights
# through the daemon, as a planner sees it. wingman-sim renders each flight (other seeds, paths,
# looks, leader sizes, image sizes, focal lengths, distortion, an exit, longer ranges, a tilted
# camera, a fast leader, more noise), a wingmand on a free loopback port tracks it (`wingman
# --json track`, as fast as it goes, range from the box's area), and every per-frame answer is
# compared with the flight's truth.csv. Per flight: the share of visible frames with a
# measurement (tracking or uncertain), the median and 90th percentile of the relative range
# error, the share of measured frames whose range error is within twice the reported
# range_sigma_m (95 % for a calibrated Gaussian uncertainty), the median and 90th percentile
# of the bearing error (the angle between the true and estimated azimuth/elevation),
# and the frames measured while the leader was not visible. Then the means over the flights.
#
#   ./bench/sim_sweep.sh                      # build/release, /tmp/wingman-sim-sweep
#   ./bench/sim_sweep.sh build/default out/   # another build, another directory
#
# Extra tracker flags for every session are not taken here; the daemon's defaults are what a
# planner gets. About 4 minutes on 2 cores. Exit status: 0 ok, 1 a tool is missing or failed.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${1:-build/release}"
OUT="${2:-/tmp/wingman-sim-sweep}"
bin="${BUILD}/bin"
for t in wingman-sim wingmand wingman; do
  if [ ! -x "${bin}/${t}" ]; then
    echo "sim_sweep: ${bin}/${t} is not built (cmake --build --preset release)" >&2
    exit 1
  fi
done
mkdir -p "${OUT}"
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"${bin}/wingmand" --listen "127.0.0.1:${port}" >"${OUT}/wingmand.log" 2>&1 &
daemon=$!
trap 'kill "${daemon}" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  "${bin}/wingman" --server "127.0.0.1:${port}" health >/dev/null 2>&1 && break
  sleep 0.1
done

flights=(
  "tandem11 --seed 11"
  "thermal12 --seed 12 --look thermal"
  "orbit13 --seed 13 --path orbit"
  "zigzag14 --seed 14 --path zigzag --occluders 2"
  "climb15 --seed 15 --path climb"
  "small16 --seed 16 --target-size 0.4x0.2"
  "big17 --seed 17 --target-size 1.2x0.4"
  "hd18 --seed 18 --width 1280 --height 720 --fx 800"
  "distorted19 --seed 19 --distortion -0.3,0.1,0,0,0"
  "exit20 --seed 20 --exit"
  "wide21 --seed 21 --fx 350"
  "far22 --seed 22 --range-min 5 --range-max 15"
  "pitch23 --seed 23 --camera-pitch -10"
  "mixed24 --seed 24 --look thermal --exit --occluders 1"
  "fast25 --seed 25 --speed 6 --path zigzag"
  "noisy26 --seed 26 --noise 3 --occluders 1"
)
for f in "${flights[@]}"; do
  read -r name args <<<"${f}"
  dir="${OUT}/${name}"
  if [ ! -f "${dir}/truth.csv" ]; then
    rm -rf "${dir}"
    # shellcheck disable=SC2086
    "${bin}/wingman-sim" --out "${dir}" --frames 300 --quiet ${args}
  fi
  "${bin}/wingman" --server "127.0.0.1:${port}" --json track "${dir}" \
      --session "${name}" >"${dir}/answers.jsonl" 2>"${dir}/track.err"
done

python3 - "${OUT}" "${flights[@]}" <<'EOF'
import csv, json, math, statistics, sys
out, flights = sys.argv[1], [f.split()[0] for f in sys.argv[2:]]
def pct(v, q):
    return sorted(v)[min(len(v) - 1, int(q * len(v)))] if v else float("nan")
print(f"{'flight':12s} {'measured':>8s} {'range med':>9s} {'range p90':>9s} {'in 2 sigma':>10s} "
      f"{'bearing med':>11s} {'bearing p90':>11s} {'absent+box':>10s}")
rows = []
for name in flights:
    truth = {int(r["frame"]): r for r in csv.DictReader(open(f"{out}/{name}/truth.csv"))}
    rel, ang, visible, measured, false, covered = [], [], 0, 0, 0, 0
    for line in open(f"{out}/{name}/answers.jsonl"):
        if not line.startswith("{"):
            continue
        a = json.loads(line)
        t = truth.get(a["frame"])
        if t is None:
            continue
        seen = t["visible"] in ("1", "true")
        has = a.get("status") in ("tracking", "uncertain") and a.get("range_m") is not None
        if seen:
            visible += 1
            if has:
                measured += 1
                r = float(t["range_m"])
                rel.append(abs(a["range_m"] - r) / r)
                # The reported uncertainty's coverage: within 2 sigma (95 % if calibrated).
                if abs(a["range_m"] - r) <= 2.0 * (a.get("range_sigma_m") or 0.0):
                    covered += 1
                ang.append(math.degrees(math.hypot(a["azimuth_rad"] - float(t["azimuth_rad"]),
                                                   a["elevation_rad"] - float(t["elevation_rad"]))))
        elif has:
            false += 1
    share = measured / max(visible, 1)
    rows.append((share, statistics.median(rel) if rel else float("nan"),
                 statistics.median(ang) if ang else float("nan"), pct(ang, 0.9), false,
                 covered, measured))
    print(f"{name:12s} {share:8.3f} {100 * rows[-1][1]:8.2f}% {100 * pct(rel, 0.9):8.1f}% "
          f"{covered / max(measured, 1):10.3f} "
          f"{rows[-1][2]:10.3f}° {rows[-1][3]:10.2f}° {false:10d}")
print(f"mean measured {statistics.mean(r[0] for r in rows):.3f} (worst {min(r[0] for r in rows):.3f}); "
      f"median range error {100 * statistics.median(r[1] for r in rows):.2f}%; "
      f"median bearing error {statistics.median(r[2] for r in rows):.3f}°; "
      f"worst bearing p90 {max(r[3] for r in rows):.2f}°; "
      f"frames measured while not visible {sum(r[4] for r in rows)}; "
      f"range within 2 sigma {sum(r[5] for r in rows) / max(sum(r[6] for r in rows), 1):.3f}")
EOF
