#include "store/h5_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "store/h5_handle.h"

namespace riser::store {

H5Writer::H5Writer(std::string path) : path_(std::move(path)), partial_(path_ + ".partial") {
  SilenceHdf5();
  // The HDF5 1.8 format or later: attributes above 64 KiB (a case text up to the server's 256 KiB
  // limit, an average's /members lines) go to dense storage instead of failing in the object
  // header. Every HDF5 since 1.8 (2008), h5py included, reads it.
  H5Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST);
  file_ = H5Fcreate(partial_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
  if (file_ < 0) throw H5Error("cannot create HDF5 file '" + partial_ + "'");
}

H5Writer::~H5Writer() {
  if (file_ >= 0) {
    H5Fclose(file_);
    std::error_code ec;
    std::filesystem::remove(partial_, ec);
  }
}

void H5Writer::CreateGroup(const std::string& name) {
  if (file_ < 0) throw H5Error("write to committed file '" + path_ + "'");
  if (name == "/" || H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0) return;
  H5Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  H5Handle g(H5Gcreate2(file_, name.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.ok()) throw H5Error("cannot create group '" + name + "' in '" + path_ + "'");
}

void H5Writer::WriteDataset(const std::string& name, hid_t type, int rank, const hsize_t* dims,
                            const void* data) {
  if (file_ < 0) throw H5Error("write to committed file '" + path_ + "'");
  H5Handle space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
  H5Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  H5Handle ds(
      H5Dcreate2(file_, name.c_str(), type, space.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Dclose);
  if (!ds.ok()) throw H5Error("cannot create dataset '" + name + "' in '" + path_ + "'");
  if (H5Dwrite(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    throw H5Error("cannot write dataset '" + name + "' in '" + path_ + "'");
  }
}

namespace {
void RequireFinite(const std::string& name, std::span<const double> values) {
  for (std::size_t k = 0; k < values.size(); ++k) {
    if (!std::isfinite(values[k])) {
      throw H5Error("refusing to write non-finite value " + std::to_string(values[k]) +
                    " at index " + std::to_string(k) + " of dataset '" + name + "'");
    }
  }
}
}  // namespace

void H5Writer::WriteVector(const std::string& name, std::span<const double> values) {
  RequireFinite(name, values);
  const hsize_t dims[1] = {values.size()};
  WriteDataset(name, H5T_NATIVE_DOUBLE, 1, dims, values.data());
}

void H5Writer::WriteVectorInt(const std::string& name, std::span<const std::int64_t> values) {
  const hsize_t dims[1] = {values.size()};
  WriteDataset(name, H5T_NATIVE_INT64, 1, dims, values.data());
}

void H5Writer::WriteVectorUint64(const std::string& name, std::span<const std::uint64_t> values) {
  const hsize_t dims[1] = {values.size()};
  WriteDataset(name, H5T_NATIVE_UINT64, 1, dims, values.data());
}

void H5Writer::WriteMatrix(const std::string& name, std::size_t rows, std::size_t cols,
                           std::span<const double> values) {
  if (values.size() != rows * cols) {
    throw H5Error("dataset '" + name + "': " + std::to_string(values.size()) +
                  " values do not fill " + std::to_string(rows) + " x " + std::to_string(cols));
  }
  RequireFinite(name, values);
  const hsize_t dims[2] = {rows, cols};
  WriteDataset(name, H5T_NATIVE_DOUBLE, 2, dims, values.data());
}

hid_t H5Writer::OpenObject(const std::string& object) {
  if (file_ < 0) throw H5Error("write to committed file '" + path_ + "'");
  if (object != "/" && H5Lexists(file_, object.c_str(), H5P_DEFAULT) <= 0) CreateGroup(object);
  const hid_t obj = H5Oopen(file_, object.c_str(), H5P_DEFAULT);
  if (obj < 0) throw H5Error("cannot open '" + object + "' in '" + path_ + "'");
  return obj;
}

void H5Writer::SetAttribute(const std::string& object, const std::string& attr,
                            const std::string& value) {
  H5Handle obj(OpenObject(object), CloseH5Object);
  H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<std::size_t>(1, value.size()));
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  if (H5Aexists(obj.get(), attr.c_str()) > 0) H5Adelete(obj.get(), attr.c_str());
  H5Handle a(H5Acreate2(obj.get(), attr.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
             H5Aclose);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  if (!a.ok() || H5Awrite(a.get(), type.get(), padded.data()) < 0) {
    throw H5Error("cannot write attribute '" + attr + "' on '" + object + "'");
  }
}

void H5Writer::SetAttributeVector(const std::string& object, const std::string& attr,
                                  std::span<const double> values) {
  RequireFinite(object + "@" + attr, values);
  H5Handle obj(OpenObject(object), CloseH5Object);
  const hsize_t dims[1] = {values.size()};
  H5Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  if (H5Aexists(obj.get(), attr.c_str()) > 0) H5Adelete(obj.get(), attr.c_str());
  H5Handle a(
      H5Acreate2(obj.get(), attr.c_str(), H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose);
  if (!a.ok() || H5Awrite(a.get(), H5T_NATIVE_DOUBLE, values.data()) < 0) {
    throw H5Error("cannot write attribute '" + attr + "' on '" + object + "'");
  }
}

void H5Writer::SetScalarAttribute(const std::string& object, const std::string& attr, hid_t type,
                                  const void* value) {
  H5Handle obj(OpenObject(object), CloseH5Object);
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  if (H5Aexists(obj.get(), attr.c_str()) > 0) H5Adelete(obj.get(), attr.c_str());
  H5Handle a(H5Acreate2(obj.get(), attr.c_str(), type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
             H5Aclose);
  if (!a.ok() || H5Awrite(a.get(), type, value) < 0) {
    throw H5Error("cannot write attribute '" + attr + "' on '" + object + "'");
  }
}

void H5Writer::SetAttribute(const std::string& object, const std::string& attr, double value) {
  RequireFinite(object + "@" + attr, std::span<const double>(&value, 1));
  SetScalarAttribute(object, attr, H5T_NATIVE_DOUBLE, &value);
}

void H5Writer::SetAttribute(const std::string& object, const std::string& attr,
                            std::int64_t value) {
  SetScalarAttribute(object, attr, H5T_NATIVE_INT64, &value);
}

void H5Writer::SetAttributeUint64(const std::string& object, const std::string& attr,
                                  std::uint64_t value) {
  SetScalarAttribute(object, attr, H5T_NATIVE_UINT64, &value);
}

void H5Writer::Commit() {
  if (file_ < 0) throw H5Error("'" + path_ + "' is already committed");
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
  const herr_t rc = H5Fclose(file_);
  file_ = -1;
  if (rc < 0) throw H5Error("cannot close '" + partial_ + "'");
  std::error_code ec;
  std::filesystem::rename(partial_, path_, ec);
  if (ec) throw H5Error("cannot rename '" + partial_ + "' to '" + path_ + "': " + ec.message());
}

H5Reader::H5Reader(const std::string& path) : path_(path) {
  SilenceHdf5();
  file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file_ < 0) throw H5Error("cannot open HDF5 file '" + path + "'");
}

H5Reader::~H5Reader() {
  if (file_ >= 0) H5Fclose(file_);
}

bool H5Reader::HasAttribute(const std::string& object, const std::string& attr) const {
  const htri_t r = H5Aexists_by_name(file_, object.c_str(), attr.c_str(), H5P_DEFAULT);
  if (r < 0) throw H5Error(path_ + ": cannot look up attribute " + attr + " of " + object);
  return r > 0;
}

bool H5Reader::Exists(const std::string& name) const {
  if (name == "/") return true;
  // H5Lexists needs every parent to exist: walk the path.
  std::size_t pos = 1;
  while (true) {
    const std::size_t next = name.find('/', pos);
    const std::string prefix = name.substr(0, next);
    if (H5Lexists(file_, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (next == std::string::npos) return true;
    pos = next + 1;
  }
}

std::vector<hsize_t> H5Reader::Shape(const std::string& name) const {
  H5Handle ds(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) throw H5Error("no dataset '" + name + "' in '" + path_ + "'");
  H5Handle space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return dims;
}

void H5Reader::ReadAll(const std::string& name, hid_t type, void* out) const {
  H5Handle ds(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (H5Dread(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) {
    throw H5Error("cannot read dataset '" + name + "' in '" + path_ + "'");
  }
}

template <class T>
std::vector<T> H5Reader::ReadVectorAs(const std::string& name, hid_t type) const {
  std::size_t n = 1;
  for (hsize_t d : Shape(name)) n *= d;
  std::vector<T> out(n);
  if (n > 0) ReadAll(name, type, out.data());
  return out;
}

std::vector<double> H5Reader::ReadVector(const std::string& name) const {
  return ReadVectorAs<double>(name, H5T_NATIVE_DOUBLE);
}

std::vector<std::int64_t> H5Reader::ReadVectorInt(const std::string& name) const {
  return ReadVectorAs<std::int64_t>(name, H5T_NATIVE_INT64);
}

std::vector<std::uint64_t> H5Reader::ReadVectorUint64(const std::string& name) const {
  return ReadVectorAs<std::uint64_t>(name, H5T_NATIVE_UINT64);
}

namespace {
hid_t OpenAttribute(hid_t file, const std::string& path, const std::string& object,
                    const std::string& attr) {
  const hid_t a = H5Aopen_by_name(file, object.c_str(), attr.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) throw H5Error("no attribute '" + attr + "' on '" + object + "' in '" + path + "'");
  return a;
}
}  // namespace

std::string H5Reader::ReadStringAttribute(const std::string& object,
                                          const std::string& attr) const {
  H5Handle a(OpenAttribute(file_, path_, object, attr), H5Aclose);
  H5Handle type(H5Aget_type(a.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING) {
    throw H5Error("attribute '" + attr + "' on '" + object + "' is not a string");
  }
  if (H5Tis_variable_str(type.get()) > 0) {
    char* s = nullptr;
    H5Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));  // h5py writes UTF-8, HDF5 reads ASCII
    if (H5Aread(a.get(), mem.get(), &s) < 0) {
      throw H5Error("cannot read attribute '" + attr + "' on '" + object + "' as a string");
    }
    std::string out = s ? s : "";
    H5free_memory(s);
    return out;
  }
  const std::size_t size = H5Tget_size(type.get());
  std::string out(size, '\0');
  H5Aread(a.get(), type.get(), out.data());
  while (!out.empty() && out.back() == '\0') out.pop_back();
  return out;
}

std::vector<double> H5Reader::ReadDoubleVectorAttribute(const std::string& object,
                                                        const std::string& attr) const {
  H5Handle a(OpenAttribute(file_, path_, object, attr), H5Aclose);
  H5Handle space(H5Aget_space(a.get()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  std::vector<double> out(static_cast<std::size_t>(std::max<hssize_t>(n, 0)));
  if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, out.data()) < 0) {
    throw H5Error("cannot read attribute '" + attr + "' on '" + object + "' as double");
  }
  return out;
}

double H5Reader::ReadDoubleAttribute(const std::string& object, const std::string& attr) const {
  const auto v = ReadDoubleVectorAttribute(object, attr);
  if (v.size() != 1) throw H5Error("attribute '" + attr + "' on '" + object + "' is not scalar");
  return v[0];
}

std::int64_t H5Reader::ReadIntAttribute(const std::string& object, const std::string& attr) const {
  H5Handle a(OpenAttribute(file_, path_, object, attr), H5Aclose);
  std::int64_t v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) {
    throw H5Error("cannot read attribute '" + attr + "' on '" + object + "' as integer");
  }
  return v;
}

std::uint64_t H5Reader::ReadUint64Attribute(const std::string& object,
                                            const std::string& attr) const {
  H5Handle a(OpenAttribute(file_, path_, object, attr), H5Aclose);
  H5Handle type(H5Aget_type(a.get()), H5Tclose);
  H5Handle space(H5Aget_space(a.get()), H5Sclose);
  if (H5Tget_class(type.get()) != H5T_INTEGER || H5Tget_size(type.get()) != 8 ||
      H5Sget_simple_extent_npoints(space.get()) != 1) {
    throw H5Error("attribute '" + attr + "' on '" + object + "' in '" + path_ +
                  "' is not a scalar 64-bit integer");
  }
  // A signed attribute is read as int64 and its bits kept: HDF5 would clip a negative value when
  // converting it to uint64.
  const bool is_unsigned = H5Tget_sign(type.get()) == H5T_SGN_NONE;
  std::uint64_t u = 0;
  std::int64_t s = 0;
  const herr_t rc = is_unsigned ? H5Aread(a.get(), H5T_NATIVE_UINT64, &u)
                                : H5Aread(a.get(), H5T_NATIVE_INT64, &s);
  if (rc >= 0) return is_unsigned ? u : static_cast<std::uint64_t>(s);
  throw H5Error("cannot read attribute '" + attr + "' on '" + object + "' as an unsigned integer");
}

std::vector<std::string> H5Reader::ListGroup(const std::string& group) const {
  H5Handle g(H5Gopen2(file_, group.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) throw H5Error("no group '" + group + "' in '" + path_ + "'");
  H5G_info_t info;
  H5Gget_info(g.get(), &info);
  std::vector<std::string> names;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t len =
        H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    std::vector<char> buf(static_cast<std::size_t>(len) + 1, '\0');
    H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, k, buf.data(), buf.size(),
                       H5P_DEFAULT);
    names.emplace_back(buf.data());
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace riser::store
