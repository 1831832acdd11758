#!/usr/bin/env bash
# Idempotent setup on Debian 12: system packages for headless rendering, the Python venv with
# the pinned MuJoCo wheel (whose libmujoco the Rust crates link), the release build, and the
# Python extension. Each step is skipped when it is already done.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

MUJOCO_VERSION=3.17.0
SYSTEM_PACKAGES=(libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 python3-venv pkg-config libfontconfig1-dev fonts-dejavu-core
    libudev-dev libxkbcommon-x11-0 libxcursor1 libxrandr2 libxi6 libx11-xcb1 xvfb xdotool strace)

say() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }

# 1. System packages (EGL with Mesa's software device, OSMesa, venv support, fonts for plots;
#    for teleoperation: libudev for the SpaceMouse and gamepads, the X11 libraries the viewer
#    window loads, and Xvfb with xdotool for its tests; strace for the test that counts what a
#    policy episode opens).
missing=()
for package in "${SYSTEM_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if ((${#missing[@]})); then
    say "installing system packages: ${missing[*]}"
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# 2. Python venv with the pinned MuJoCo wheel and the project's Python dependencies.
if [ ! -x .venv/bin/python ]; then
    say "creating .venv"
    python3 -m venv .venv
fi
requirements=python/requirements-dev.txt
stamp=.venv/.m4d-requirements
if ! cmp -s "$requirements" "$stamp"; then
    say "installing Python packages from $requirements"
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -r "$requirements"
    cp "$requirements" "$stamp"
fi

# 3. Link the wheel's libmujoco where .cargo/config.toml points the Rust build.
wheel_lib=$(.venv/bin/python -c "import mujoco, os; print(os.path.join(os.path.dirname(mujoco.__file__), 'libmujoco.so.$MUJOCO_VERSION'))")
[ -f "$wheel_lib" ] || { echo "error: $wheel_lib not found; is mujoco==$MUJOCO_VERSION installed in .venv?" >&2; exit 1; }
mkdir -p .mujoco/lib
ln -sfn "$wheel_lib" ".mujoco/lib/libmujoco.so.$MUJOCO_VERSION"
ln -sfn "libmujoco.so.$MUJOCO_VERSION" .mujoco/lib/libmujoco.so

# 4. Release build of the CLI and libraries.
say "building (cargo build --release)"
cargo build --release --quiet

# 5. The Python extension, installed into the venv in development mode.
say "building the Python extension (maturin develop --release)"
(cd python && VIRTUAL_ENV="$root/.venv" PATH="$root/.venv/bin:$PATH" "$root/.venv/bin/maturin" develop --release --quiet >/dev/null)
say "ready: target/release/m4d, .venv (import m4diffuser)"
