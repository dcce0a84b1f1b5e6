#!/usr/bin/env bash
# bench/gpu_bundle.sh [--check] [--validation] [--tar] [BUILD_DIR] [OUT_DIR]: packs what
# bench/gpu_check.sh runs (wingman-kernel-bench and the Vulkan parity tests) with every shared
# library they load, the C and C++ runtimes, the dynamic loader and the Vulkan loader included,
# so that the check runs on a GPU machine of any Linux distribution: it needs only the kernel and
# the GPU driver's Vulkan ICD (its manifest and libraries). run.sh starts each binary through the
# bundled dynamic loader, so the bundle's glibc is the one used (a build on Debian 12 needs glibc
# 2.36, which Ubuntu 22.04, say, does not have), and points the Vulkan loader at the driver when
# the standard manifest directories have none. The SPIR-V is embedded in the binaries. Build
# here, copy OUT_DIR there, run OUT_DIR/run.sh.
#
#   ./bench/gpu_bundle.sh                           # build/release -> build/gpu-bundle
#   ./bench/gpu_bundle.sh --check build/default /tmp/bundle
#   ./bench/gpu_bundle.sh --validation --tar        # with the Khronos validation layer (22 MB),
#                                                   # and build/gpu-bundle.tar.xz (about 18 MB)
#
# On a lent device machine (a copy of this working tree, 64 MiB at most, with the tarball
# carried): tar -xJf build/gpu-bundle.tar.xz -C /tmp && OUT=$OUT /tmp/gpu-bundle/run.sh
#
# --validation packs VK_LAYER_KHRONOS_validation, so that the parity tests run with it there
# (without it they run with a warning that the layer is missing). --check then proves the bundle
# self-contained here: every library each binary resolves through the bundled loader is in the
# bundle, and the bundled benchmark runs through run.sh's setup (--quick).
# Exit status: 0 ok, 1 a binary is missing or the check failed.
set -euo pipefail
check=0
validation=0
tar=0
while [ $# -gt 0 ]; do
  case "$1" in
    --check) check=1; shift ;;
    --validation) validation=1; shift ;;
    --tar) tar=1; shift ;;
    *) break ;;
  esac
done
cd "$(dirname "$0")/.."
BUILD="${1:-build/release}"
OUT="${2:-build/gpu-bundle}"
BINS=(wingman-kernel-bench vulkan_fft_test vulkan_features_test vulkan_response_test
      vulkan_spectral_test vulkan_backend_test)
LDSO=ld-linux-x86-64.so.2
LDCONFIG=$(command -v ldconfig || echo /sbin/ldconfig)  # not on a user's PATH on Debian

rm -rf "$OUT"
mkdir -p "$OUT/bin" "$OUT/lib"
for b in "${BINS[@]}"; do
  if [ ! -x "$BUILD/bin/$b" ]; then
    echo "gpu_bundle: $BUILD/bin/$b is not built (cmake --build --preset release)" >&2
    exit 1
  fi
  cp "$BUILD/bin/$b" "$OUT/bin/"
  strip --strip-debug "$OUT/bin/$b"  # the device's carry limit is 64 MiB
  # ldd lines: "libfoo.so.1 => /path/libfoo.so.1 (0x...)", and the loader's "/lib64/ld-linux...".
  ldd "$BUILD/bin/$b" | awk '$2 == "=>" && $3 ~ /^\// { print $1, $3 } $1 ~ /^\/.*ld-linux/ { print "'$LDSO'", $1 }' |
    while read -r name path; do cp -Ln "$path" "$OUT/lib/$name" 2>/dev/null || true; done
done
# glibc's compatibility stubs, which a GPU driver's libraries may still name: ours, to match the
# bundled libc (the host's would need their own libc's private symbols).
for stub in libpthread.so.0 libdl.so.2 librt.so.1; do
  path=$("$LDCONFIG" -p | awk -v n="$stub" '$1 == n && $0 ~ /x86-64/ && !p { print $NF; p = 1 }')
  [ -n "$path" ] && cp -Ln "$path" "$OUT/lib/$stub" 2>/dev/null || true
done
if [ "$validation" = 1 ]; then
  manifest=/usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json
  layer=$("$LDCONFIG" -p | awk '$1 == "libVkLayer_khronos_validation.so" && !p { print $NF; p = 1 }')
  if [ ! -f "$manifest" ] || [ -z "$layer" ]; then
    echo "gpu_bundle: --validation needs vulkan-validationlayers installed here" >&2
    exit 1
  fi
  mkdir -p "$OUT/layers"
  cp "$manifest" "$OUT/layers/"
  cp -L "$layer" "$OUT/lib/"
fi
cp bench/gpu_check.sh "$OUT/"
cat >"$OUT/run.sh" <<'RUN'
#!/usr/bin/env bash
# Runs the Vulkan parity tests and wingman-kernel-bench from this bundle (bench/gpu_check.sh),
# each binary through the bundled dynamic loader and libraries.
here="$(cd "$(dirname "$0")" && pwd)"
# The bundle's libraries first; then a driver's library folder that the loader's cache may
# not list (NVIDIA's container runtime mounts it at /usr/local/nvidia).
libs="$here/lib"
for d in /usr/local/nvidia/lib64 /usr/local/nvidia/lib; do [ -d "$d" ] && libs="$libs:$d"; done
export WINGMAN_LDSO="$here/lib/ld-linux-x86-64.so.2" WINGMAN_LIBS="$libs"
[ -d "$here/layers" ] && export VK_LAYER_PATH="$here/layers"
# The driver's manifest: the loader looks in /usr/share/vulkan/icd.d and /etc/vulkan/icd.d; a
# driver mounted elsewhere (NVIDIA's container runtime: /usr/local/nvidia) is named explicitly.
found=0
for m in /usr/share/vulkan/icd.d/*.json /usr/local/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json; do
  [ -f "$m" ] && found=1
done
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ] && [ "$found" = 0 ]; then
  for m in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json /usr/local/nvidia/icd.d/nvidia_icd.json; do
    if [ -f "$m" ]; then export VK_DRIVER_FILES="$m"; break; fi
  done
  [ -n "${VK_DRIVER_FILES:-}" ] || echo "run.sh: no Vulkan driver manifest found (icd.d); the check will find no GPU" >&2
fi
exec bash "$here/gpu_check.sh" "$here"
RUN
chmod +x "$OUT/run.sh"
echo "gpu_bundle: $OUT ($(ls "$OUT/lib" | wc -l) libraries, $(du -sh "$OUT" | cut -f1)); run $OUT/run.sh there"
if [ "$tar" = 1 ]; then
  tar -cJf "$OUT.tar.xz" -C "$(dirname "$OUT")" "$(basename "$OUT")"
  echo "gpu_bundle: $OUT.tar.xz ($(du -sh "$OUT.tar.xz" | cut -f1))"
fi

if [ "$check" = 1 ]; then
  fail=0
  lib="$(cd "$OUT/lib" && pwd)"
  for b in "${BINS[@]}"; do
    # What the bundled loader resolves, with only the bundle on its path.
    while read -r name path; do
      case "$path" in
        "$lib"/*) ;;
        *) echo "gpu_bundle: $b loads $name from $path, outside the bundle" >&2; fail=1 ;;
      esac
    done < <("$lib/$LDSO" --list --library-path "$lib" "$OUT/bin/$b" | awk '$2 == "=>" { print $1, $3 }')
  done
  WINGMAN_LDSO="$lib/$LDSO" WINGMAN_LIBS="$lib" "$lib/$LDSO" --library-path "$lib" \
    "$OUT/bin/wingman-kernel-bench" --quick --csv "$OUT/check.csv" >/dev/null 2>"$OUT/check.log" ||
    { echo "gpu_bundle: the bundled benchmark failed" >&2; fail=1; }
  [ "$(head -1 "$OUT/check.csv" 2>/dev/null)" = "backend,device,kernel,size,batch,median_us,p95_us,patches_per_s" ] ||
    { echo "gpu_bundle: no CSV from the bundled benchmark" >&2; fail=1; }
  [ "$fail" = 0 ] && echo "gpu_bundle: self-contained, and the bundled benchmark runs"
  exit "$fail"
fi
