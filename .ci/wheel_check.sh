#!/usr/bin/env bash
# Wheel check: build the abi3 wheel, install it into a fresh virtual environment whose PATH has
# no Rust toolchain, import it there and run a short simulation (.ci/wheel_smoke.py).
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

python3 -m pip install --quiet maturin
python3 -m maturin build --release --out "$work/dist"
shopt -s nullglob
wheels=("$work"/dist/activevertex-*-abi3-*.whl)
if [[ ${#wheels[@]} -ne 1 ]]; then
    echo "wheel check: expected one abi3 wheel, found: $(ls "$work/dist")" >&2
    exit 1
fi
wheel="${wheels[0]}"
echo "wheel check: built $(basename "$wheel")"
# The listing first: grep -q stops reading at the first match, which would break the pipe.
listing="$(python3 -m zipfile -l "$wheel")"
if ! grep -q 'dist-info/licenses/LICENSE' <<<"$listing"; then
    echo "wheel check: the wheel carries no LICENSE" >&2
    exit 1
fi

python3 -m venv "$work/venv"
# Only the new environment and the system's basic tools: no cargo, no rustc.
clean=(env -u CARGO_HOME -u RUSTUP_HOME -u RUSTUP_TOOLCHAIN -u VIRTUAL_ENV "PATH=$work/venv/bin:/usr/bin:/bin")
for tool in cargo rustc rustup; do
    if "${clean[@]}" sh -c "command -v $tool" >/dev/null; then
        echo "wheel check: $tool is on the clean PATH; the check would not show that no toolchain is needed" >&2
        exit 1
    fi
done
# Binary packages only: nothing is compiled on installation. The interop extra (pandas) too.
"${clean[@]}" python -m pip install --quiet --only-binary=:all: "${wheel}[interop]"
cp .ci/wheel_smoke.py "$work/"
(cd "$work" && "${clean[@]}" python wheel_smoke.py)
