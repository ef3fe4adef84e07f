#!/usr/bin/env bash
# Installs vkenv on Debian 12 or 13 from this checkout: the system packages it needs
# (Vulkan loader, lavapipe, glslang, SPIR-V tools, spirv-cross for shader reflection, the
# Khronos validation layer, EGL and Mesa's llvmpipe for the OpenGL comparison, Python venv),
# a virtual environment in .venv, and the package into it.
# Traced reflections use ray queries (VK_KHR_ray_query), which lavapipe has from Mesa 25:
# on Debian 12, whose own Mesa is 22.3, lavapipe comes from the distribution's backports
# (bookworm-backports, read from the same mirror as the system's own sources); Debian 13
# ships Mesa 25. vkenv runs on 22.3 too (a BVH traversed in the shader instead).
#   bash tools/install.sh          # the renderer and what it needs to render (vkenv render,
#                                  # batch, bake, plan, devices): about 150 MB of .venv
#   bash tools/install.sh --all    # and every extra: report (vkenv accuracy's plots and
#                                  # FLIP), gl (compare-gl), video (MP4), truth (Mitsuba 3,
#                                  # the path-traced ground truth, and LLVM 19 for its
#                                  # fastest variant, llvm_ad_rgb, the benchmarks' rival),
#                                  # cluster (Ray), denoise (Intel Open Image Denoise)
#   bash tools/install.sh --test   # --all, the test dependencies (pytest, ruff, hatchling,
#                                  # hypothesis), and Debian 12's own lavapipe 22.3 unpacked
#                                  # into .venv/lavapipe-22.3 (tests of the path without ray
#                                  # queries run on it: tools/old_lavapipe.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-}" in
    ""|--all|--test) ;;
    *) echo "vkenv install: unknown option ${1}; use none, --all or --test" >&2; exit 1;;
esac

packages=(python3 python3-venv python3-pip libvulkan1 mesa-vulkan-drivers glslang-tools
          spirv-tools spirv-cross vulkan-validationlayers vulkan-tools
          libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0)
# Mitsuba's llvm_ad_rgb variant (benchmarks/bench_vs_truth.py's rival) needs LLVM >= 16;
# Debian 12 and 13 both have LLVM 19's library (found through DRJIT_LIBLLVM_PATH)
[ -n "${1:-}" ] && packages+=(libllvm19)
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

# Debian 12: lavapipe with ray queries from bookworm-backports (Mesa 25; it needs libdrm
# from the same suite). Skipped where the installed Mesa is 25 or newer already.
codename="$(. /etc/os-release && echo "${VERSION_CODENAME:-}")"
mesa="$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)"
if [ "$codename" = "bookworm" ] && dpkg --compare-versions "$mesa" lt 25; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    list=/etc/apt/sources.list.d/vkenv-bookworm-backports.list
    if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
        # the mirror the system's own bookworm packages come from
        mirror="$(grep -rhs -A3 '^Types: deb' /etc/apt/sources.list.d/*.sources \
                  | awk '/^URIs:/ {print $2; exit}')"
        [ -n "$mirror" ] || mirror="$(awk '$1 == "deb" && $3 == "bookworm" {print $2; exit}' \
                                     /etc/apt/sources.list 2>/dev/null)"
        [ -n "$mirror" ] || { echo "vkenv install: no Debian mirror found in /etc/apt" >&2; exit 1; }
        echo "vkenv install: adding bookworm-backports ($mirror) for Mesa 25's lavapipe"
        echo "deb $mirror bookworm-backports main" | $sudo tee "$list" >/dev/null
    fi
    echo "vkenv install: mesa-vulkan-drivers from bookworm-backports (ray queries)"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        -t bookworm-backports mesa-vulkan-drivers libdrm2 libdrm-amdgpu1
fi


[ -x .venv/bin/python ] || python3 -m venv .venv

# the tests' second driver: Debian 12's own lavapipe 22.3 (no ray queries), unpacked
old=.venv/lavapipe-22.3
if [ "${1:-}" = "--test" ] && [ "$codename" = "bookworm" ] && [ ! -f "$old/icd.json" ]; then
    echo "vkenv install: Debian 12's lavapipe 22.3 into $old (the tests without ray queries)"
    rm -rf "$old.part" && mkdir -p "$old.part/deb"
    (cd "$old.part/deb" && apt-get download -qq -o APT::Sandbox::User=root mesa-vulkan-drivers/bookworm)
    dpkg-deb -x "$old.part"/deb/*.deb "$old.part/root"
    lib="$(cd "$old.part/root" && find . -name libvulkan_lvp.so | head -1)"
    [ -n "$lib" ] || { echo "vkenv install: no libvulkan_lvp.so in Mesa 22.3's package" >&2; exit 1; }
    lib="$PWD/$old/root/${lib#./}"
    printf '{"file_format_version": "1.0.0", "ICD": {"library_path": "%s", "api_version": "1.1.230"}}\n' \
        "$lib" > "$old.part/icd.json"
    rm -rf "$old.part/deb" "$old"
    mv "$old.part" "$old"
fi

.venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip
# report: vkenv accuracy's plots and FLIP; gl: vkenv compare-gl's OpenGL backend; video: MP4;
# truth: Mitsuba 3, the path-traced ground truth of whole scenes (vkenv.truth); cluster: Ray,
# for vkenv batch --ray; denoise: Intel Open Image Denoise (vkenv render --denoise). Without
# a flag none of them: the renderer alone.
extra=""
[ "${1:-}" = "--all" ] && extra="[report,gl,video,truth,cluster,denoise]"
[ "${1:-}" = "--test" ] && extra="[report,gl,video,truth,cluster,denoise,test]"
.venv/bin/python -m pip install -q --disable-pip-version-check -e ".${extra}"
if [ -z "$extra" ]; then
    echo "vkenv install: done (.venv/bin/vkenv; the renderer only: bash tools/install.sh --all adds the extras)"
else
    echo "vkenv install: done (.venv/bin/vkenv, extras ${extra})"
fi
