#!/usr/bin/env bash
# bench/gpu_bundle.sh [--check] [BUILD_DIR] [OUT_DIR]: packs what bench/gpu_check.sh runs
# (wingman-kernel-bench and the Vulkan parity tests) with every shared library they load beyond
# the base system (glibc, libstdc++, libgcc_s, the dynamic loader) and the Vulkan loader, so that
# the check runs on a machine that has a GPU driver and libvulkan1 but not OpenCV, abseil, TBB,
# BLAS or googletest: build here, copy OUT_DIR there, run OUT_DIR/run.sh. The SPIR-V is embedded
# in the binaries.
#
#   ./bench/gpu_bundle.sh                           # build/release -> build/gpu-bundle
#   ./bench/gpu_bundle.sh --check build/default /tmp/bundle
#
# --check then proves the bundle self-contained here: every library each binary resolves (with
# only the bundle on LD_LIBRARY_PATH) is in the bundle or in the allowed base set, and the bundled
# benchmark runs (--quick). Exit status: 0 ok, 1 a binary is missing or the check failed.
set -euo pipefail
check=0
if [ "${1:-}" = "--check" ]; then
  check=1
  shift
fi
cd "$(dirname "$0")/.."
BUILD="${1:-build/release}"
OUT="${2:-build/gpu-bundle}"
# Base libraries every Linux machine with a Vulkan driver has; everything else travels.
BASE='^(linux-vdso|ld-linux|libc|libm|libdl|librt|libpthread|libstdc\+\+|libgcc_s|libvulkan)\.so'
BINS=(wingman-kernel-bench vulkan_fft_test vulkan_features_test vulkan_response_test
      vulkan_spectral_test vulkan_backend_test)

rm -rf "$OUT"
mkdir -p "$OUT/bin" "$OUT/lib"
for b in "${BINS[@]}"; do
  if [ ! -x "$BUILD/bin/$b" ]; then
    echo "gpu_bundle: $BUILD/bin/$b is not built (cmake --build --preset release)" >&2
    exit 1
  fi
  cp "$BUILD/bin/$b" "$OUT/bin/"
  strip --strip-debug "$OUT/bin/$b"  # the device's carry limit is 64 MiB
  # ldd lines: "libfoo.so.1 => /path/libfoo.so.1 (0x...)".
  ldd "$BUILD/bin/$b" | awk '$2 == "=>" && $3 ~ /^\// { print $1, $3 }' | while read -r name path; do
    if ! [[ "$name" =~ $BASE ]]; then cp -Ln "$path" "$OUT/lib/$name" 2>/dev/null || true; fi
  done
done
cp bench/gpu_check.sh "$OUT/"
cat >"$OUT/run.sh" <<'EOF'
#!/usr/bin/env bash
# Runs the Vulkan parity tests and wingman-kernel-bench from this bundle (bench/gpu_check.sh).
here="$(cd "$(dirname "$0")" && pwd)"
export LD_LIBRARY_PATH="$here/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
exec bash "$here/gpu_check.sh" "$here"
EOF
chmod +x "$OUT/run.sh"
echo "gpu_bundle: $OUT ($(ls "$OUT/lib" | wc -l) libraries, $(du -sh "$OUT" | cut -f1)); run $OUT/run.sh there"

if [ "$check" = 1 ]; then
  fail=0
  for b in "${BINS[@]}"; do
    while read -r name path; do
      if [[ "$name" =~ $BASE ]]; then continue; fi
      case "$path" in
        "$(cd "$OUT/lib" && pwd)"/*) ;;
        *) echo "gpu_bundle: $b loads $name from $path, outside the bundle" >&2; fail=1 ;;
      esac
    done < <(LD_LIBRARY_PATH="$OUT/lib" ldd "$OUT/bin/$b" | awk '$2 == "=>" { print $1, $3 }')
  done
  LD_LIBRARY_PATH="$OUT/lib" "$OUT/bin/wingman-kernel-bench" --quick --csv "$OUT/check.csv" \
    >/dev/null 2>"$OUT/check.log" || { echo "gpu_bundle: the bundled benchmark failed" >&2; fail=1; }
  [ "$(head -1 "$OUT/check.csv" 2>/dev/null)" = "backend,device,kernel,size,batch,median_us,p95_us,patches_per_s" ] ||
    { echo "gpu_bundle: no CSV from the bundled benchmark" >&2; fail=1; }
  [ "$fail" = 0 ] && echo "gpu_bundle: self-contained, and the bundled benchmark runs"
  exit "$fail"
fi
