#!/usr/bin/env bash
# System packages the tests use: the CC0 furniture catalog of Sweet Home 3D (read by th-world's
# assets module; its test skips with a note when the package is absent).
set -euo pipefail
apt-get update -qq && apt-get install -y -qq sweethome3d-furniture
