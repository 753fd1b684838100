#!/usr/bin/env bash
# Everything the test suite needs on a fresh machine.
set -euo pipefail
