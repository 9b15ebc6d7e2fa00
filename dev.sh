#!/usr/bin/env bash
# One entry point for a fresh machine (Python 3.11 + pip):
#   bash dev.sh run    set up .venv, install jumboctl, run the main job (jumboctl reproduce, jumboctl round)
#   bash dev.sh test   set up .venv, install jumboctl with test tools and Debian's chromium (apt,
#                      for the HMI's browser tests), run ruff and the whole test suite
set -euo pipefail
cd "$(dirname "$0")"
PY="${PYTHON:-python3}"
VENV=.venv
STAMP="$VENV/.jumboctl-installed"
want="$(cat pyproject.toml | sha256sum | cut -d' ' -f1)"

setup() {
    if [ ! -x "$VENV/bin/python" ]; then
        "$PY" -m venv "$VENV"
    fi
    if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$want" ]; then
        "$VENV/bin/python" -m pip install -q --upgrade pip
        "$VENV/bin/python" -m pip install -q -e '.[dev]'
        echo "$want" > "$STAMP"
    fi
}

browser() {
    # the HMI's browser tests drive Debian's chromium through Playwright (no browser download)
    if [ ! -x /usr/bin/chromium ]; then
        SUDO=""
        if [ "$(id -u)" != 0 ] && command -v sudo >/dev/null; then SUDO=sudo; fi
        $SUDO apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
            chromium fonts-dejavu-core >/dev/null
    fi
}

cmd="${1:-run}"
shift || true
case "$cmd" in
    run)
        setup
        # the main job: the paper's Figure 8, then a whole drilling round on the built-in plan;
        # both always run, and the exit status is the worse of the two
        set +e
        "$VENV/bin/jumboctl" reproduce --outdir out/reproduce "$@"
        rc1=$?
        "$VENV/bin/jumboctl" round example --db out/round/round.db --outdir out/round
        rc2=$?
        set -e
        exit $(( rc1 > rc2 ? rc1 : rc2 ))
        ;;
    test)
        setup
        browser
        "$VENV/bin/ruff" check src tests benchmarks scripts
        export MPLBACKEND=Agg
        # numba's cache of the main kernels, compiled once in two processes (on a fresh clone
        # the suite's many runtime, CLI and HMI processes would each compile them again)
        "$VENV/bin/python" scripts/warm_numba.py || true
        set +e
        "$VENV/bin/python" -m pytest -q -n 2 "$@"
        rc=$?
        set -e
        exit $rc
        ;;
    *)
        echo "usage: bash dev.sh run|test [args]" >&2
        exit 2
        ;;
esac
