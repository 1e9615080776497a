#!/usr/bin/env bash
# Fails when a C++ file of the project differs from what clang-format (with
# the repository's .clang-format) would write. `make format` rewrites them.
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.hpp')
clang-format --dry-run -Werror "${files[@]}"
echo "check-format: ${#files[@]} files as clang-format writes them"
