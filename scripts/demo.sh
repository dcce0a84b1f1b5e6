#!/usr/bin/env bash
# Command one of the README: installs the packages, builds the release configuration and runs
# the main job, on nothing but this machine (no data to download, no GPU needed):
#   1. wingman-sim renders a simulated tandem flight (a follower's camera filming its leader,
#      with true 3-D geometry, a pillar in the way) into wingman-demo-out/flight;
#   2. wingmand, the daemon, starts on a free loopback port;
#   3. `wingman track` plays the flight into it in real time (the camera process) while
#      wingman-planner-example (the navigation process) watches the estimates, asks for follow
#      waypoints and prints, per second of flight, the true and estimated range and bearing and
#      the waypoint, then a summary (range and bearing errors, re-acquisitions, waypoints);
#   4. wingmand is stopped with SIGTERM.
# Outputs in wingman-demo-out/: range_bearing.png (true vs estimated range, azimuth, elevation,
# visibility and status over the flight), track.avi (the annotated flight), track.txt (the
# camera process's per-frame lines), wingmand.log, planner.txt.
# Extra arguments go to wingman-sim (e.g. --look thermal --path zigzag --exit --seed 7); see
# `build/release/bin/wingman-sim --help`.
set -euo pipefail
cd "$(dirname "$0")/.."
# ccache: paths relative to the checkout and no working directory in the hash, so that the
# configurations share every object compiled with the same flags (the CPU-only build reuses the
# default build's), and a second clone reuses the first's.
export CCACHE_BASEDIR="${PWD}" CCACHE_NOHASHDIR=1
bash scripts/install_deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target wingmand wingman-cli wingman-sim wingman-planner-example

bin=build/release/bin
out=wingman-demo-out
rm -rf "${out}"
mkdir -p "${out}"

echo "=== 1/4 wingman-sim: a 15 s tandem flight, day camera 640x480, leader 0.6 x 0.25 m"
"${bin}/wingman-sim" --out "${out}/flight" --seed 2 --frames 450 --occluders 1 "$@"

port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
server="127.0.0.1:${port}"
echo "=== 2/4 wingmand --listen ${server}"
"${bin}/wingmand" --listen "${server}" >"${out}/wingmand.log" 2>&1 &
daemon_pid=$!
trap 'kill "${daemon_pid}" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  "${bin}/wingman" --server "${server}" health >/dev/null 2>&1 && break
  kill -0 "${daemon_pid}" 2>/dev/null || { cat "${out}/wingmand.log"; exit 1; }
  sleep 0.1
done
"${bin}/wingman" --server "${server}" health

echo "=== 3/4 camera process (wingman track, real time) + navigation process (wingman-planner-example)"
# The flight's calibration gives the leader's width and height, so the range comes from the box's
# area scale (sqrt(w h) against sqrt(W H)): the tracker estimates one scale factor, and a turning
# leader changes its aspect (README, "End to end").
"${bin}/wingman" --server "${server}" track "${out}/flight" --session leader --realtime \
    --save-video "${out}/track.avi" >"${out}/track.txt" &
track_pid=$!
"${bin}/wingman-planner-example" --server "${server}" --session leader --flight "${out}/flight" \
    --plot "${out}/range_bearing.png" | tee "${out}/planner.txt"
wait "${track_pid}"
tail -n 1 "${out}/track.txt"

echo "=== 4/4 stopping wingmand (SIGTERM)"
kill -TERM "${daemon_pid}"
wait "${daemon_pid}"
trap - EXIT
tail -n 2 "${out}/wingmand.log"
echo "outputs: ${out}/range_bearing.png ${out}/track.avi ${out}/track.txt ${out}/planner.txt"
