#include "store/xdmf.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace riser::store {

std::string XdmfText(const XdmfLayout& l) {
  std::ostringstream x;
  x.precision(17);
  x << "<?xml version=\"1.0\" ?>\n"
    << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"2.0\">\n"
    << "  <Domain>\n"
    << "    <Grid Name=\"snapshots\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& s : l.snapshots) {
    x << "      <Grid Name=\"" << s.group << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << s.time_s << "\"/>\n"
      << "        <Topology TopologyType=\"2DCoRectMesh\" Dimensions=\"" << l.ny << " " << l.nx
      << "\"/>\n"
      << "        <Geometry GeometryType=\"ORIGIN_DXDY\">\n"
      << "          <DataItem Format=\"XML\" Dimensions=\"2\" NumberType=\"Float\" Precision=\"8\">"
      << 0.5 * l.dy_m << " " << 0.5 * l.dx_m << "</DataItem>\n"
      << "          <DataItem Format=\"XML\" Dimensions=\"2\" NumberType=\"Float\" Precision=\"8\">"
      << l.dy_m << " " << l.dx_m << "</DataItem>\n"
      << "        </Geometry>\n";
    for (const auto& f : l.fields) {
      x << "        <Attribute Name=\"" << f << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << "          <DataItem Format=\"HDF\" Dimensions=\"" << l.ny << " " << l.nx
        << "\" NumberType=\"Float\" Precision=\"8\">" << l.h5_file << ":" << s.group << "/" << f
        << "</DataItem>\n"
        << "        </Attribute>\n";
    }
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  return x.str();
}

void WriteXdmf(const std::string& path, const XdmfLayout& layout) {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write XDMF file '" + partial + "'");
    out << XdmfText(layout);
    if (!out.flush()) throw std::runtime_error("cannot write XDMF file '" + partial + "'");
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) throw std::runtime_error("cannot rename '" + partial + "': " + ec.message());
}

}  // namespace riser::store
