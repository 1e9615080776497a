#!/usr/bin/env bash
# The browser tests (tests/web/page.test.js): Playwright driving Debian's
# Chromium against a `safeflight serve` the tests start on a free port.
# Usage: scripts/web-tests.sh [BUILD_DIR]   (run by ctest as web_browser_tests)
# Screenshots land in BUILD_DIR/web-artifacts/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$root/build}" && pwd)
fail() { echo "web-tests: $*" >&2; exit 1; }
command -v node >/dev/null || fail "node is missing: run scripts/install-deps.sh"
[[ -x /usr/bin/chromium ]] || fail "/usr/bin/chromium is missing: run scripts/install-deps.sh"
[[ -f "$root/tests/web/node_modules/playwright-core/package.json" ]] ||
  fail "playwright-core is missing: run scripts/install-deps.sh (npm ci in tests/web)"
[[ -x "$build/safeflight" ]] || fail "$build/safeflight is missing: build first"
cd "$root/tests/web"
SAFEFLIGHT_BIN="$build/safeflight" SAFEFLIGHT_ARTIFACTS="$build/web-artifacts" exec node --test .
