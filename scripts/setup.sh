#!/usr/bin/env bash
# Installs every system dependency of formation-mpc from Debian 12's packages, and the browser
# viewer's npm packages (viewer/package-lock.json) with `npm ci`. Idempotent: runs apt-get only
# for what is missing, 'apt-get update' only when something is, and npm ci only when
# viewer/node_modules does not match the lock file.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  cyclonedds-dev cyclonedds-tools openssl iproute2
  libmujoco-dev libqhull-dev libegl-dev libgl-dev ffmpeg
  python3 python3-matplotlib python3-numpy python3-yaml
  python3-dev pybind11-dev python3-pytest python3-venv
  chromium chromium-driver
)
# Node.js for the viewer (view/ bundles viewer/ at build time; its tests drive Chromium with
# playwright-core, which needs node >= 20): Debian's nodejs and npm unless a node is installed.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "setup: all system dependencies present"
fi

# import fmpc from /usr/bin/python3 in any folder (docs/python.md): a .pth file in the site
# folder Debian keeps for local packages, /usr/local/lib/python3.X/dist-packages (on the
# sys.path of /usr/bin/python3, untouched by apt), names the folder where the release build
# assembles the package, build/release/python (python/CMakeLists.txt). Written only if different.
repo="$(cd "$(dirname "$0")/.." && pwd)"
site_dir=$(/usr/bin/python3 -c 'import site; print(site.getsitepackages()[0])')
pth="$site_dir/formation_mpc.pth"
if [ "$(cat "$pth" 2>/dev/null)" != "$repo/build/release/python" ]; then
  echo "setup: $pth -> $repo/build/release/python (import fmpc)"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" mkdir -p "$site_dir"
  echo "$repo/build/release/python" | "${sudo_cmd[@]}" tee "$pth" >/dev/null
fi

# The viewer's npm packages (three.js, esbuild, playwright-core), exactly as locked. node_modules
# keeps a copy of the lock npm installed from: equal means nothing to do. Never downloads a browser.
viewer="$repo/viewer"
if ! cmp -s "$viewer/package-lock.json" "$viewer/node_modules/.package-lock.json.installed"; then
  echo "setup: npm ci in viewer/"
  (cd "$viewer" && npm ci --no-audit --no-fund --loglevel=error)
  cp "$viewer/package-lock.json" "$viewer/node_modules/.package-lock.json.installed"
else
  echo "setup: viewer/node_modules matches package-lock.json"
fi
node_major=$(node -p 'process.versions.node.split(".")[0]')
if ((node_major < 20)); then
  echo "setup: node $(node --version) is too old for the viewer's tests (playwright-core needs >= 20)" >&2
  exit 1
fi
