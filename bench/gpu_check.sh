#!/usr/bin/env bash
# bench/gpu_check.sh [BUILD_DIR]: the Vulkan backend's parity tests and wingman-kernel-bench on
# whatever Vulkan device this machine has, printed as one table. Meant for a machine with a real
# GPU: on a machine that has the build's libraries, build with the release preset and run it;
# on one that has only a GPU driver (a lent device machine), build here and carry the bundle of
# bench/gpu_bundle.sh, whose run.sh runs this script with the bundled runtime.
#
#   ./bench/gpu_check.sh                 # uses build/release, builds it if missing
#   OUT=/tmp/gpu ./bench/gpu_check.sh    # also keeps kernel_bench.csv, dispatch.csv (the device
#                                        # time of each step by dispatch) and the logs in $OUT
#
# Exit status: 0 when every parity test passed, 1 otherwise.
set -uo pipefail
cd "$(dirname "$0")/.."
BUILD="${1:-build/release}"
OUT="${OUT:-$(mktemp -d)}"
mkdir -p "$OUT"

TESTS=(vulkan_fft_test vulkan_features_test vulkan_response_test vulkan_spectral_test
       vulkan_backend_test)
if [ ! -x "$BUILD/bin/wingman-kernel-bench" ]; then
  echo "gpu_check: building $BUILD (release preset)"
  cmake --preset release >/dev/null && ninja -C "$BUILD" wingman-kernel-bench "${TESTS[@]}" \
    >"$OUT/build.log" 2>&1 || { echo "gpu_check: build failed, see $OUT/build.log"; exit 1; }
fi

# From a bundle (bench/gpu_bundle.sh, run.sh): every binary through the bundled dynamic loader.
run=()
if [ -n "${WINGMAN_LDSO:-}" ]; then run=("$WINGMAN_LDSO" --library-path "$WINGMAN_LIBS"); fi

if command -v vulkaninfo >/dev/null 2>&1; then
  vulkaninfo --summary 2>/dev/null | grep -E "deviceName|deviceType|apiVersion|driverName" \
    | sed 's/^[[:space:]]*/  /' >"$OUT/devices.txt" || true
fi
if command -v nvidia-smi >/dev/null 2>&1; then
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader \
    | sed 's/^/  nvidia-smi: /' >>"$OUT/devices.txt" 2>/dev/null || true
fi
[ -s "$OUT/devices.txt" ] && { echo "== devices =="; cat "$OUT/devices.txt"; echo; }

echo "== parity tests (Vulkan vs CPU backend, validation on) =="
printf '%-24s %-6s %8s %s\n' test result ms note
fail=0
for t in "${TESTS[@]}"; do
  bin="$BUILD/bin/$t"
  if [ ! -x "$bin" ]; then
    printf '%-24s %-6s %8s %s\n' "$t" "-" "-" "not built"
    continue
  fi
  start=$(date +%s%N)
  WINGMAN_VK_VALIDATION=1 "${run[@]}" "$bin" --gtest_brief=1 >"$OUT/$t.log" 2>&1
  rc=$?
  ms=$(( ($(date +%s%N) - start) / 1000000 ))
  skipped=$(grep -c "SKIPPED" "$OUT/$t.log" || true)
  passed=$(grep -oE "[0-9]+ tests?, listed below|PASSED[^0-9]*[0-9]+ tests?" "$OUT/$t.log" | tail -1)
  if [ $rc -eq 0 ]; then result=pass; else result=FAIL; fail=1; fi
  printf '%-24s %-6s %8d %s\n' "$t" "$result" "$ms" "${passed} ${skipped:+($skipped skipped lines)}"
done

echo
echo "== wingman-kernel-bench =="
"${run[@]}" "$BUILD/bin/wingman-kernel-bench" --csv "$OUT/kernel_bench.csv" --dispatch-csv "$OUT/dispatch.csv" \
  2>"$OUT/kernel_bench.log"
echo
echo "== batch-25 speed-up, Vulkan vs CPU (median, same run) =="
awk -F, 'NR > 1 && $5 == 25 { key = $3 " " $4; if ($1 == "cpu") cpu[key] = $6; if ($1 == "vulkan") vk[key] = $6; dev[$1] = $2 }
  END { for (k in vk) if (k in cpu) printf "  %-22s cpu %10.1f us  vulkan %10.1f us  speed-up %6.2fx\n", k, cpu[k], vk[k], cpu[k] / vk[k];
        printf "  devices: cpu = %s; vulkan = %s\n", dev["cpu"], dev["vulkan"] }' \
  "$OUT/kernel_bench.csv" | sort
echo
echo "== batching: cost per patch at batch 25 / at batch 1 (median, same run; < 1: batching pays) =="
awk -F, 'NR > 1 && ($5 == 1 || $5 == 25) && ($1 == "cpu" || $1 == "vulkan") {
    key = $1 " " $3 " " $4; if ($5 == 1) one[key] = $6; else many[key] = $6 / 25 }
  END { for (k in many) if (k in one) printf "  %-30s %10.1f us/patch at 1  %10.1f at 25  ratio %5.2f\n", k, one[k], many[k], many[k] / one[k] }' \
  "$OUT/kernel_bench.csv" | sort
if [ -x "$BUILD/bin/wingman-track" ]; then
  # A real tracker's frames (the built-in synthetic flight, colour histograms on), profiled:
  # the host's phases and each shader's device time per frame (not in the bundle: wingman-track
  # needs OpenCV's video and image codecs).
  echo
  echo "== wingman-track --backend vulkan --profile (built-in synthetic sequence) =="
  "$BUILD/bin/wingman-track" --synthetic day --backend vulkan --profile --quiet --no-video \
    --out "$OUT/track" 2>"$OUT/track.log" | grep -E "^(profile|summary):" || echo "  (failed, see $OUT/track.log)"
fi
echo
echo "results in $OUT"
exit $fail
