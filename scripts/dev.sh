#!/usr/bin/env bash
# seal_monitor's one set-up and run script (the README's Quick start).
#
#   bash scripts/dev.sh setup          set up .venv/ only
#   bash scripts/dev.sh test [ARGS]    set up if needed, then ruff and the whole pytest suite
#                                      (ARGS go to pytest, e.g. -k cli)
#   bash scripts/dev.sh demo [ARGS]    set up if needed, then `seal-monitor demo [ARGS]`
#
# Set-up, on a fresh machine with Python 3.11, a C/C++ compiler, cmake and make:
#   1. .venv/ at the repository root (python3 -m venv), pip pinned;
#   2. the pinned ROS 2 Jazzy wheels and tools: pip install -c constraints.txt -r requirements.txt;
#   3. the interface package seal_monitor_msgs (msg/), built with plain cmake and installed
#      straight into the venv (nothing to source afterwards);
#   4. seal_monitor itself, as an editable install (code edits show without reinstalling), plus
#      the two data files pip skips for editable installs (share/seal_monitor/package.xml and
#      the ament index marker), so get_package_share_directory('seal_monitor') works too.
# Each step is skipped when a stamp in .venv/.seal_monitor/stamps/ says its inputs (hashed)
# have not changed, so a second run installs nothing. Delete .venv/ to start from scratch.
#
# Never reads standard input; works as root, with HOME unset or unwritable, and with CI=true.
set -euo pipefail
exec </dev/null

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV="$ROOT/.venv"
STATE="$VENV/.seal_monitor"
STAMPS="$STATE/stamps"
VPY="$VENV/bin/python"
PY_MINOR="3.11"
PIP_VERSION="26.3"
# Bump when this script's way of installing changes: it invalidates every stamp.
SETUP_REVISION="1"

log() { printf '[dev.sh %(%H:%M:%S)T] %s\n' -1 "$*" >&2; }
die() { log "ERROR: $*"; exit 1; }

usage() {
  sed -n '2,8p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
}

MODE=${1:-}
case "$MODE" in
  setup | test | demo) shift ;;
  -h | --help | help) usage; exit 0 ;;
  *) usage >&2; exit 2 ;;
esac

cd "$ROOT"
T_START=$SECONDS

# --- temporary files, HOME --------------------------------------------------------------------
RUN_TMP=$(mktemp -d "${TMPDIR:-/tmp}/seal_monitor-dev.XXXXXX")
cleanup() { rm -rf "$RUN_TMP"; }
trap cleanup EXIT

if [ -z "${HOME:-}" ] || [ ! -d "$HOME" ] || [ ! -w "$HOME" ]; then
  log "HOME (${HOME:-unset}) is not a writable folder: using $RUN_TMP/home for this run"
  export HOME="$RUN_TMP/home"
  mkdir -p "$HOME"
fi

# The venv route must not mix with a ROS 2 installation sourced in this shell.
for var in PYTHONPATH AMENT_PREFIX_PATH CMAKE_PREFIX_PATH COLCON_PREFIX_PATH LD_LIBRARY_PATH \
  _ROS_WHEELS_BOOTSTRAP_COMPLETE PYTHONHOME; do
  if [ -n "${!var:-}" ]; then
    [ "$var" = _ROS_WHEELS_BOOTSTRAP_COMPLETE ] || log "ignoring $var from the environment"
    unset "$var"
  fi
done
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1 PIP_PROGRESS_BAR=off
export PIP_ROOT_USER_ACTION=ignore

# --- helpers ----------------------------------------------------------------------------------
# hash_files FILE...: sha256 over the names and contents of the files (missing ones count too).
hash_files() {
  local f
  for f in "$@"; do
    printf '== %s\n' "$f"
    if [ -f "$f" ]; then cat "$f"; fi
  done | sha256sum | cut -d' ' -f1
}

stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPS"; printf '%s\n' "$2" >"$STAMPS/$1"; }

find_python() {
  local candidate
  for candidate in "${SEAL_MONITOR_PYTHON:-}" "python$PY_MINOR" python3; do
    [ -n "$candidate" ] || continue
    command -v "$candidate" >/dev/null 2>&1 || continue
    if "$candidate" -c "import sys; sys.exit(sys.version_info[:2] != (3, 11))" 2>/dev/null; then
      command -v "$candidate"
      return 0
    fi
  done
  return 1
}

# --- set-up steps -----------------------------------------------------------------------------
setup_venv() {
  if [ -x "$VPY" ] && "$VPY" -c "import sys; sys.exit(sys.version_info[:2] != (3, 11))" \
    2>/dev/null; then
    return 0
  fi
  local python
  python=$(find_python) || die "Python $PY_MINOR not found (tried \$SEAL_MONITOR_PYTHON, python$PY_MINOR, python3): the pinned ROS 2 wheels are for CPython $PY_MINOR"
  if [ -e "$VENV" ]; then
    log "$VENV exists but has no working Python $PY_MINOR: recreating it"
  fi
  log "creating $VENV with $python ($("$python" --version 2>&1))"
  "$python" -m venv --clear "$VENV"
}

setup_deps() {
  local key
  key=$(printf '%s\n' "rev=$SETUP_REVISION" "pip=$PIP_VERSION" "$("$VPY" -c 'import sys; print(sys.version)')" \
    "$(hash_files constraints.txt requirements.txt)" | sha256sum | cut -d' ' -f1)
  DEPS_KEY=$key
  if stamp_ok deps "$key" && [ -x "$VENV/bin/colcon" ] && [ -x "$VENV/bin/ruff" ]; then
    log "python packages: up to date (constraints.txt, requirements.txt unchanged)"
    return 0
  fi
  local t0=$SECONDS
  if [ "$("$VPY" -m pip --version | cut -d' ' -f2)" != "$PIP_VERSION" ]; then
    log "pip: installing pip==$PIP_VERSION"
    "$VPY" -m pip install --quiet "pip==$PIP_VERSION"
  fi
  log "python packages: pip install -c constraints.txt -r requirements.txt"
  "$VPY" -m pip install -c constraints.txt -r requirements.txt
  stamp_set deps "$key"
  log "python packages: done in $((SECONDS - t0)) s"
}

msg_sources() {
  find msg -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.action' \
    -o -name CMakeLists.txt -o -name package.xml \) | LC_ALL=C sort
}

setup_msgs() {
  local key build t0 sources
  mapfile -t sources < <(msg_sources)
  key=$(printf '%s\n' "$DEPS_KEY" "$(hash_files "${sources[@]}")" | sha256sum | cut -d' ' -f1)
  local site="$VENV/lib/python$PY_MINOR/site-packages"
  if stamp_ok msgs "$key" && [ -f "$site/seal_monitor_msgs/__init__.py" ]; then
    log "seal_monitor_msgs: up to date (msg/ unchanged)"
    return 0
  fi
  command -v cmake >/dev/null || die "cmake not found: it builds the interface package msg/"
  command -v make >/dev/null || die "make not found: it builds the interface package msg/"
  command -v c++ >/dev/null || die "a C++ compiler (c++) not found: it builds msg/"
  t0=$SECONDS
  build="$STATE/build/seal_monitor_msgs"
  mkdir -p "$build"
  local blog="$STATE/build/seal_monitor_msgs.log"
  log "seal_monitor_msgs: cmake configure, build, install into $VENV (log: $blog)"
  if ! (
    export AMENT_PREFIX_PATH="$VENV" PATH="$VENV/bin:$PATH"
    set -x
    cmake -S msg -B "$build" \
      -DCMAKE_INSTALL_PREFIX="$VENV" -DCMAKE_PREFIX_PATH="$VENV" \
      -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
      -DPython3_EXECUTABLE="$VPY" -DPYTHON_EXECUTABLE="$VPY"
    cmake --build "$build" --parallel "$(nproc)"
    cmake --install "$build"
  ) >"$blog" 2>&1; then
    tail -n 60 "$blog" >&2
    die "seal_monitor_msgs: build failed (whole log: $blog)"
  fi
  grep -E 'replaced /opt/python/' "$blog" | sed 's/^-- /  /' >&2 || true
  "$VPY" -c "import seal_monitor_msgs.msg, seal_monitor_msgs.srv" ||
    die "seal_monitor_msgs: built and installed, but does not import"
  stamp_set msgs "$key"
  log "seal_monitor_msgs: done in $((SECONDS - t0)) s"
}

setup_package() {
  local key t0
  key=$(printf '%s\n' "rev=$SETUP_REVISION" "root=$ROOT" \
    "$(hash_files setup.py setup.cfg package.xml resource/seal_monitor \
      seal_monitor/params/*.yaml launch/seal_monitor.launch.py)" |
    sha256sum | cut -d' ' -f1)
  if stamp_ok package "$key" && [ -x "$VENV/bin/seal-monitor" ] &&
    [ -x "$VENV/bin/seal_monitor_node" ] && [ -f "$VENV/share/seal_monitor/package.xml" ] &&
    [ -f "$VENV/share/seal_monitor/launch/seal_monitor.launch.py" ]; then
    log "seal_monitor: up to date (editable install; setup.py, setup.cfg, package.xml unchanged)"
    return 0
  fi
  t0=$SECONDS
  log "seal_monitor: pip install --editable . (console scripts seal-monitor, seal_monitor_node)"
  "$VPY" -m pip install --quiet --no-deps --no-build-isolation --editable .
  # pip skips data_files for editable installs: install them as colcon would.
  install -D -m 644 package.xml "$VENV/share/seal_monitor/package.xml"
  install -D -m 644 resource/seal_monitor \
    "$VENV/share/ament_index/resource_index/packages/seal_monitor"
  # the parameter files and the launch file, where get_package_share_directory looks
  install -d "$VENV/share/seal_monitor/params" "$VENV/share/seal_monitor/launch"
  install -m 644 seal_monitor/params/*.yaml "$VENV/share/seal_monitor/params/"
  install -m 644 launch/seal_monitor.launch.py "$VENV/share/seal_monitor/launch/"
  # ros2 run looks for executables in <prefix>/lib/<package>/.
  mkdir -p "$VENV/lib/seal_monitor"
  ln -sfn ../../bin/seal_monitor_node "$VENV/lib/seal_monitor/seal_monitor_node"
  stamp_set package "$key"
  log "seal_monitor: done in $((SECONDS - t0)) s"
}

run_setup() {
  local t0=$SECONDS lock
  lock="${TMPDIR:-/tmp}/seal_monitor-dev-$(printf '%s' "$ROOT" | sha256sum | cut -c1-12).lock"
  if command -v flock >/dev/null; then
    exec 9>"$lock"
    if ! flock -n 9; then
      log "another dev.sh is setting up $VENV: waiting for it"
      flock -w 1200 9 || die "timed out waiting for the set-up lock $lock"
    fi
  fi
  log "set-up of $VENV"
  setup_venv
  setup_deps
  setup_msgs
  setup_package
  # compile the engine's numba kernels into their disk cache once, so the node, the tools and
  # the tests start warm (numba re-checks the cache itself: nothing recompiles when warm)
  log "engine: warming the numba cache"
  "$VPY" -m seal_monitor.twin.warmup || die "the engine failed to compile (see above)"
  if command -v flock >/dev/null; then exec 9>&-; fi
  log "set-up complete in $((SECONDS - t0)) s: $VENV/bin/seal-monitor is ready"
}

# --- modes ------------------------------------------------------------------------------------
run_tests() {
  local rc=0 t0
  t0=$SECONDS
  log "ruff check ."
  "$VENV/bin/ruff" check --no-cache . || die "ruff check failed"

  # Isolated DDS for the whole run: localhost only, logs in a temp folder. test/conftest.py
  # claims a ROS domain id that no other run on this machine holds, for the pytest session.
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  export ROS_LOG_DIR="$RUN_TMP/ros_log"
  unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS ROS_DISCOVERY_SERVER ROS_DOMAIN_ID
  mkdir -p "$ROS_LOG_DIR"
  log "pytest test/ (DDS localhost-only, ROS_LOG_DIR=$ROS_LOG_DIR)"
  "$VPY" -m pytest -p no:cacheprovider test "$@" || rc=$?
  case $rc in
    0) log "tests passed in $((SECONDS - t0)) s (ruff + pytest)" ;;
    5) die "pytest collected no tests (exit 5): that counts as a failure" ;;
    *) die "pytest failed (exit $rc)" ;;
  esac
}

run_demo() {
  local rc=0
  log "seal-monitor demo $*"
  "$VENV/bin/seal-monitor" demo "$@" || rc=$?
  if [ "$rc" -ne 0 ]; then
    log "ERROR: seal-monitor demo exited with status $rc"
    exit "$rc"
  fi
}

run_setup
case "$MODE" in
  setup) ;;
  test) run_tests "$@" ;;
  demo) run_demo "$@" ;;
esac
log "dev.sh $MODE: finished in $((SECONDS - T_START)) s"
