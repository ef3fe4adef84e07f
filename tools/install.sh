#!/usr/bin/env bash
# Installs vkenv on Debian 12 from this checkout: the system packages it needs (Vulkan
# loader, lavapipe, glslang, SPIR-V tools, spirv-cross for shader reflection, the Khronos
# validation layer, EGL and Mesa's llvmpipe for the OpenGL comparison, Python venv), a
# virtual environment in .venv, and the package into it.
#   bash tools/install.sh          # the package and its runtime dependencies
#   bash tools/install.sh --test   # also the test dependencies (pytest, ruff, hatchling)
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(python3 python3-venv python3-pip libvulkan1 mesa-vulkan-drivers glslang-tools
          spirv-tools spirv-cross vulkan-validationlayers vulkan-tools
          libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    echo "vkenv install: apt-get install ${missing[*]}"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip
# report: vkenv accuracy's plots and FLIP; gl: vkenv compare-gl's OpenGL backend; video: MP4;
# truth: Mitsuba 3, the path-traced ground truth of whole scenes (vkenv.truth); cluster: Ray,
# for vkenv batch --ray
extra="[report,gl,video,truth,cluster]"
[ "${1:-}" = "--test" ] && extra="[report,gl,video,truth,cluster,test]"
.venv/bin/python -m pip install -q --disable-pip-version-check -e ".${extra}"
echo "vkenv install: done (.venv/bin/vkenv)"
