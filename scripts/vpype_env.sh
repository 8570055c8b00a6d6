# Sourced by the bench_*_vs_vpype.sh scripts: puts vpype (from PyPI, in its own virtual environment
# under target/vpype-venv, or $VPYPE_VENV) and a release build of penplot in place.
venv=${VPYPE_VENV:-target/vpype-venv}
if [ ! -x "$venv/bin/vpype" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q vpype
fi
cargo build --release -q
