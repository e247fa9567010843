// HDF5 result files: a writer that creates groups on demand, refuses non-finite values (a result
// never carries a silent NaN), and publishes the file atomically (written as PATH.partial, renamed
// on Commit, so a crash never leaves a half-written result under the final name); and a reader
// for tests, the ensemble averager and `riser report`.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace riser::store {

class H5Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class H5Writer {
 public:
  // Creates PATH.partial (truncating any leftover); the result appears as PATH only on Commit().
  explicit H5Writer(std::string path);
  ~H5Writer();  // without Commit(): closes and deletes the partial file
  H5Writer(const H5Writer&) = delete;
  H5Writer& operator=(const H5Writer&) = delete;

  // Datasets: `name` is an absolute path such as "/probes/wall_y10/eps_s"; parent groups are
  // created as needed. Throws H5Error naming the dataset and the index of the first non-finite
  // value.
  void WriteVector(const std::string& name, std::span<const double> values);
  void WriteVectorInt(const std::string& name, std::span<const std::int64_t> values);
  void WriteVectorUint64(const std::string& name, std::span<const std::uint64_t> values);
  // Row-major rows x cols matrix (rows = ny, cols = nx for fields).
  void WriteMatrix(const std::string& name, std::size_t rows, std::size_t cols,
                   std::span<const double> values);

  // Attributes on a group or dataset ("/" for the root); the object must exist (groups are made).
  void SetAttribute(const std::string& object, const std::string& attr, const std::string& value);
  void SetAttribute(const std::string& object, const std::string& attr, double value);
  void SetAttribute(const std::string& object, const std::string& attr, std::int64_t value);
  // An unsigned 64-bit attribute (H5T_NATIVE_UINT64): seeds, so h5dump, h5py and riser all show
  // the value itself.
  void SetAttributeUint64(const std::string& object, const std::string& attr, std::uint64_t value);
  void SetAttributeVector(const std::string& object, const std::string& attr,
                          std::span<const double> values);

  void CreateGroup(const std::string& name);

  // Flushes, closes and renames PATH.partial to PATH. No writes are allowed afterwards.
  void Commit();

  const std::string& path() const { return path_; }

 private:
  hid_t OpenObject(const std::string& object);
  void SetScalarAttribute(const std::string& object, const std::string& attr, hid_t type,
                          const void* value);
  void WriteDataset(const std::string& name, hid_t type, int rank, const hsize_t* dims,
                    const void* data);
  std::string path_;
  std::string partial_;
  hid_t file_ = -1;
};

class H5Reader {
 public:
  explicit H5Reader(const std::string& path);
  ~H5Reader();
  H5Reader(const H5Reader&) = delete;
  H5Reader& operator=(const H5Reader&) = delete;

  bool Exists(const std::string& name) const;
  // Whether the object (which must exist) carries the attribute.
  bool HasAttribute(const std::string& object, const std::string& attr) const;
  std::vector<double> ReadVector(const std::string& name) const;  // any rank, flattened
  std::vector<std::int64_t> ReadVectorInt(const std::string& name) const;
  std::vector<std::uint64_t> ReadVectorUint64(const std::string& name) const;
  std::vector<hsize_t> Shape(const std::string& name) const;
  std::string ReadStringAttribute(const std::string& object, const std::string& attr) const;
  double ReadDoubleAttribute(const std::string& object, const std::string& attr) const;
  std::int64_t ReadIntAttribute(const std::string& object, const std::string& attr) const;
  // An unsigned attribute; a signed 64-bit one (files of solver 0.3.0 and before stored seeds as
  // the int64 with the same bits) is read back as those bits. Other classes throw.
  std::uint64_t ReadUint64Attribute(const std::string& object, const std::string& attr) const;
  std::vector<double> ReadDoubleVectorAttribute(const std::string& object,
                                                const std::string& attr) const;
  std::vector<std::string> ListGroup(const std::string& group) const;  // member names, sorted

 private:
  // Every value of dataset `name` into `out` (room for all of them) as the memory type `type`.
  void ReadAll(const std::string& name, hid_t type, void* out) const;
  template <class T>
  std::vector<T> ReadVectorAs(const std::string& name, hid_t type) const;
  std::string path_;
  hid_t file_ = -1;
};

}  // namespace riser::store
