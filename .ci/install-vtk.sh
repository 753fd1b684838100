#!/bin/bash
# Install Debian's VTK for Python (python3-vtk9) for tests/it/vtk_series.rs:
# an independent reader of repose's ParaView time series.
set -euo pipefail
if /usr/bin/python3 -c "import vtkmodules.vtkIOXML" >/dev/null 2>&1; then
    echo "python3-vtk9 already installed"
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends python3-vtk9 >/dev/null
/usr/bin/python3 -c "import vtkmodules.vtkIOXML; print('python3-vtk9', vtkmodules.vtkIOXML.__name__)"
