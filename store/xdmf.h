// XDMF (version 2) description of the field snapshots of an HDF5 result, so ParaView opens them as
// a time series without a plug-in. Cell-centred fields are described as node data on the mesh of
// cell centres (a 2DCoRectMesh with origin (dx/2, dy/2) and spacing (dx, dy)).
#pragma once

#include <string>
#include <vector>

namespace riser::store {

struct XdmfSnapshot {
  double time_s = 0;
  std::string group;  // HDF5 group holding the fields, e.g. "/snapshots/3"
};

struct XdmfLayout {
  int nx = 0, ny = 0;               // cells
  double dx_m = 0, dy_m = 0;        // cell size
  std::string h5_file;              // HDF5 file name as seen from the XDMF file (same folder)
  std::vector<std::string> fields;  // dataset names inside each snapshot group, each ny x nx
  std::vector<XdmfSnapshot> snapshots;
};

// The XDMF document text.
std::string XdmfText(const XdmfLayout& layout);

// Writes XdmfText to path (atomically: PATH.partial, then rename). Throws std::runtime_error.
void WriteXdmf(const std::string& path, const XdmfLayout& layout);

}  // namespace riser::store
