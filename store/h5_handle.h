// The HDF5 C API's plumbing shared by store/'s HDF5 code (h5_file.cpp, h5_compare.cpp): a scoped
// handle, and the silencing of HDF5's own error printing.
#pragma once

#include <hdf5.h>

namespace riser::store {

// Scoped HDF5 handle closed with the given function.
class H5Handle {
 public:
  H5Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Handle() {
    if (id_ >= 0) close_(id_);
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

inline herr_t CloseH5Object(hid_t id) { return H5Oclose(id); }

// HDF5 prints its error stack to stderr by default; riser reports errors by exception instead.
// The setting is per thread in a thread-safe HDF5 (Debian's is), so each thread makes it once.
inline void SilenceHdf5() {
  thread_local const bool silenced = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)silenced;
}

}  // namespace riser::store
