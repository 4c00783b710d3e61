#!/usr/bin/env bash
# One-step set-up for runout on Debian 12: installs exactly the Debian packages the project
# needs (only those missing), configures and builds in Release, then
#   ./setup.sh demo   runs the main job on the bundled data (output in out/shenzhen_demo/)
#   ./setup.sh test   runs the whole test suite through CTest
#   ./setup.sh build  only builds
# Idempotent and non-interactive; run as root or with sudo available.
set -euo pipefail
cd "$(dirname "$0")"

# Build tools and the libraries listed in docs/dependencies.md (why each one is there).
packages=(
  g++ make cmake git
  libcgal-dev libgmp-dev libmpfr-dev libboost-dev   # CGAL: constrained Delaunay triangulation
  libgdal-dev                                       # GDAL/OGR: rasters, vectors, CRS, warping
  libeigen3-dev                                     # Eigen: small dense linear algebra
  libvtk9-dev                                       # VTK: ParaView output
  libhdf5-dev                                       # HDF5: terrain, particle and checkpoint files
  nlohmann-json3-dev                                # JSON configuration and summaries
  libcli11-dev                                      # command-line parsing
  libgtest-dev                                      # GoogleTest
  pkgconf libcairo2-dev fonts-dejavu-core           # Cairo: PNG maps and plots (DejaVu for their text)
  libopenmpi-dev openmpi-bin                        # Open MPI: an ensemble's members over ranks (mpirun)
)

missing=()
for package in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$package" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$package")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi
  "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

jobs=$(nproc)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DRUNOUT_NATIVE_ARCH=ON  # built and run on this machine
cmake --build build --parallel "$jobs"

case "${1:-build}" in
  build) ;;
  demo)
    # The coarse Shenzhen pipeline end to end (about 1.5 min on 2 cores): the synthetic
    # Shenzhen-like site (docs/shenzhen_site.md) -> terrain -> fill (dx 20 m, m0 0.57) ->
    # simulate (the dilatancy model of Liang et al. 2017, 200 s) -> post (map, figures,
    # comparison with the reconstructed deposit outline) -> report.
    rm -rf out/shenzhen_demo
    ./build/apps/runout/runout --threads "$jobs" pipeline run pipelines/shenzhen_demo.json
    echo "setup: demo written to out/shenzhen_demo/:"
    echo "       the map        out/shenzhen_demo/post/deposit_map.png"
    echo "       the figures    out/shenzhen_demo/post/post.json (L_M, H_M, deposit, IoU with the outline; also metrics.csv)"
    echo "       the report     out/shenzhen_demo/report.md"
    echo "       GIS / ParaView post/deposit_thickness.tif, post/deposit_outline.gpkg; simulate/snapshots.pvd, post/deposit.vti"
    ;;
  test)
    ctest --test-dir build --output-on-failure --parallel "$jobs"
    ;;
  *)
    echo "usage: ./setup.sh [build|demo|test]" >&2
    exit 2
    ;;
esac
