#!/usr/bin/env bash
# Writes docs/cli.md, the command-line reference, from the `sgp` binary's
# own definitions (`sgp --markdown-help`: every command's --help as
# Markdown). client/cli/tests/cli_doc.rs fails when the committed page and
# the binary differ: run this after changing a command's flags or help.
# Usage: scripts/cli-doc.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q -p sgp-cli --bin sgp
"${CARGO_TARGET_DIR:-target}/debug/sgp" --markdown-help > docs/cli.md
echo "docs/cli.md: $(wc -l < docs/cli.md) lines"
