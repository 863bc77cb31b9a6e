#!/usr/bin/env bash
# The table-top pose range the benchmarks use, as build-views and render-scenes read it: the
# camera within +-60 deg around the object and 20-50 deg above the table, rolled by up to 5 deg,
# at DIST_MIN-DIST_MAX metres; a 640x480 camera with f = 525 px. Printed on stdout.
#   scripts/pose_range.sh DIST_MIN_M DIST_MAX_M
set -euo pipefail
cat <<YAML
longitude_min_deg: -60
longitude_max_deg: 60
latitude_min_deg: 20
latitude_max_deg: 50
roll_min_deg: -5
roll_max_deg: 5
distance_min_m: $1
distance_max_m: $2
camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
YAML
