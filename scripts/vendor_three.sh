#!/bin/sh
# Vendor three.js from the npm registry into the HMI's static folder (src/jumboctl/hmi/static/three).
# Usage: scripts/vendor_three.sh [VERSION]   (default: the version in that folder's README.md)
set -eu
VERSION=${1:-0.187.0}
DEST=$(cd "$(dirname "$0")/.." && pwd)/src/jumboctl/hmi/static/three
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
(cd "$TMP" && npm pack "three@$VERSION" >/dev/null && tar xzf "three-$VERSION.tgz")
P=$TMP/package
cp "$P/build/three.core.js" "$P/build/three.module.js" "$P/LICENSE" "$DEST/"
sed "s#^} from 'three';#} from './three.module.js';#" \
    "$P/examples/jsm/controls/OrbitControls.js" > "$DEST/OrbitControls.js"
if grep -q "from 'three'" "$DEST/OrbitControls.js"; then
    echo "error: OrbitControls.js still imports 'three' (its import line changed upstream)" >&2
    exit 2
fi
(cd "$TMP" && sha256sum "three-$VERSION.tgz")
echo "vendored three@$VERSION into $DEST (update its README.md: version and sha256)"
