# Shared by the study scripts: run from anywhere, use this checkout's bgc.
#   BGC       the bgc command (default: target/release/bgc of this checkout, built
#             with `cargo build --release` if missing)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ -z "${BGC:-}" ]; then
    BGC="$root/target/release/bgc"
    [ -x "$BGC" ] || cargo build --release --bin bgc
fi
