#!/usr/bin/env bash
# Installs the Debian 12 packages vqm needs to build, test and run (as root, or with sudo).
# Only what is missing is installed, so a second run needs no network.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libglm-dev                      # the math library
  libvulkan-dev                   # Vulkan headers and loader
  libvulkan-volk-dev              # volk: opens the loader at run time, so its absence is an error message
  mesa-vulkan-drivers             # lavapipe, the software Vulkan device
  vulkan-validationlayers         # Khronos validation, on in every GPU test
  vulkan-tools                    # vulkaninfo, for diagnosis
  glslang-tools spirv-tools       # GLSL -> SPIR-V at build time, and spirv-val
  libgtest-dev libgmock-dev       # tests
  libbenchmark-dev                # benchmarks
  libeigen3-dev                   # a peer in the benchmarks
  libfast-float-dev               # number parsing in the readers
  nlohmann-json3-dev libtinygltf-dev
  liblzf-dev                      # LZF of PCD's binary_compressed
  libpng-dev                      # PNG files of the renderer (host/render)
  clang-14 libclang-rt-14-dev      # scripts/fuzz.sh: libFuzzer with ASan and UBSan
  python3 universal-ctags         # scripts/function-lengths.sh
  python3-matplotlib              # bench/chart.py (for /usr/bin/python3)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "vqm setup: installing ${missing[*]}" >&2
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q
  $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
