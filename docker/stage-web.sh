#!/bin/bash
# Copies the dashboard as `amsim serve` serves it into DEST: web/'s own files and, from
# web/node_modules (installed by scripts/bootstrap), only the vendor files the page loads
# (index.html's stylesheet and import map: three's and uPlot's browser builds), with their
# licences. Leaves out the dev dependencies (playwright-core) and the unit tests.
#   docker/stage-web.sh WEB_DIR DEST
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: docker/stage-web.sh WEB_DIR DEST" >&2
  exit 2
fi
web="$1"
dest="$2"
for needed in index.html css js node_modules/three/build node_modules/uplot/dist; do
  [ -e "$web/$needed" ] || {
    echo "stage-web: $web/$needed is missing (run scripts/bootstrap to install web/node_modules)" >&2
    exit 1
  }
done

mkdir -p "$dest"
cp -R "$web/index.html" "$web/css" "$web/js" "$dest/"
# three.module.js imports ./three.core.js: the build directory goes whole.
for package_files in three:build uplot:dist; do
  package="${package_files%%:*}"
  files="${package_files#*:}"
  mkdir -p "$dest/node_modules/$package"
  cp -R "$web/node_modules/$package/$files" "$dest/node_modules/$package/"
  cp "$web/node_modules/$package/LICENSE" "$web/node_modules/$package/package.json" \
    "$dest/node_modules/$package/"
done
