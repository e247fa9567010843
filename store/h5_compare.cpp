#include "store/h5_compare.h"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <sstream>

#include "store/h5_file.h"  // H5Error
#include "store/h5_handle.h"

namespace riser::store {
namespace {

// What a dataset or attribute holds: its type and shape, its bytes in the native layout (or the
// text of a variable-length string), and for numbers the values as doubles.
struct Value {
  H5T_class_t type_class = H5T_NO_CLASS;
  std::size_t type_size = 0;
  bool is_signed = false;
  std::vector<hsize_t> dims;
  std::vector<unsigned char> bytes;
  std::vector<double> numbers;

  bool Numeric() const { return type_class == H5T_INTEGER || type_class == H5T_FLOAT; }
  std::string TypeName() const {
    std::ostringstream os;
    switch (type_class) {
      case H5T_INTEGER:
        os << (is_signed ? "int" : "uint") << 8 * type_size;
        break;
      case H5T_FLOAT:
        os << "float" << 8 * type_size;
        break;
      case H5T_STRING:
        os << "string";
        break;
      default:
        os << "HDF5 class " << static_cast<int>(type_class);
    }
    return os.str();
  }
  std::string ShapeName() const {
    if (dims.empty()) return "scalar";
    std::string s;
    for (std::size_t k = 0; k < dims.size(); ++k) {
      if (k) s += " x ";
      s += std::to_string(dims[k]);
    }
    return s;
  }
};

// Reads a dataset (is_dataset) or an attribute through the given HDF5 calls.
Value ReadValue(hid_t id, bool is_dataset, const std::string& entry, const std::string& path) {
  Value v;
  H5Handle type(is_dataset ? H5Dget_type(id) : H5Aget_type(id), H5Tclose);
  H5Handle space(is_dataset ? H5Dget_space(id) : H5Aget_space(id), H5Sclose);
  if (!type.ok() || !space.ok()) throw H5Error(path + ": cannot read the type of " + entry);
  v.type_class = H5Tget_class(type.get());
  v.type_size = H5Tget_size(type.get());
  v.is_signed = v.type_class == H5T_INTEGER && H5Tget_sign(type.get()) == H5T_SGN_2;
  const int rank = std::max(H5Sget_simple_extent_ndims(space.get()), 0);
  v.dims.resize(static_cast<std::size_t>(rank));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), v.dims.data(), nullptr);
  const auto n =
      static_cast<std::size_t>(std::max<hssize_t>(H5Sget_simple_extent_npoints(space.get()), 0));
  const auto read = [&](hid_t mem, void* buf) {
    const herr_t rc =
        is_dataset ? H5Dread(id, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) : H5Aread(id, mem, buf);
    if (rc < 0) throw H5Error(path + ": cannot read " + entry);
  };
  // Texts are compared as texts: fixed-size (riser's) and variable-length (h5py's) strings with
  // the same characters are equal, whatever their padding.
  if (v.type_class == H5T_STRING) v.type_size = 0;
  if (v.type_class == H5T_STRING && H5Tis_variable_str(type.get()) <= 0) {
    const std::size_t size = H5Tget_size(type.get());
    std::vector<char> raw(n * size);
    if (n > 0) read(type.get(), raw.data());
    for (std::size_t k = 0; k < n; ++k) {
      const char* s = raw.data() + k * size;
      v.bytes.insert(v.bytes.end(), s, s + strnlen(s, size));
      v.bytes.push_back(0);
    }
    return v;
  }
  if (v.type_class == H5T_STRING) {
    std::vector<char*> strings(n, nullptr);
    H5Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
    if (n > 0) read(mem.get(), strings.data());
    for (char* s : strings) {
      const std::size_t len = s ? std::strlen(s) : 0;
      v.bytes.insert(v.bytes.end(), s, s + len);
      v.bytes.push_back(0);
      H5free_memory(s);
    }
    return v;
  }
  H5Handle mem(H5Tget_native_type(type.get(), H5T_DIR_ASCEND), H5Tclose);
  if (!mem.ok()) throw H5Error(path + ": " + entry + " has a type riser cannot compare");
  v.bytes.resize(n * H5Tget_size(mem.get()));
  if (n > 0) read(mem.get(), v.bytes.data());
  if (v.Numeric()) {
    v.numbers.resize(n);
    if (n > 0) read(H5T_NATIVE_DOUBLE, v.numbers.data());
  }
  return v;
}

// Every group, dataset and attribute of one file, by entry name.
struct Entry {
  enum Kind { kGroup, kDataset, kAttribute } kind;
  std::string object;     // the group or dataset
  std::string attribute;  // for kAttribute
};

struct VisitState {
  const H5CompareOptions* options;
  std::map<std::string, Entry>* entries;
  hid_t file;
};

bool Skipped(const H5CompareOptions& o, const std::string& object) {
  return std::any_of(o.skip_groups.begin(), o.skip_groups.end(), [&](const std::string& g) {
    return object == g || object.rfind(g + "/", 0) == 0;
  });
}

struct AttributeVisit {
  const H5CompareOptions* options;
  std::string object;
  std::map<std::string, Entry>* entries;
};

herr_t AddAttribute(hid_t, const char* name, const H5A_info_t*, void* data) {
  auto* st = static_cast<AttributeVisit*>(data);
  const std::string key = st->object + "@" + name;
  const auto& skip = st->options->skip_attributes;
  if (std::find(skip.begin(), skip.end(), key) == skip.end()) {
    (*st->entries)[key] = Entry{Entry::kAttribute, st->object, name};
  }
  return 0;
}

void AddAttributes(hid_t obj, const std::string& object, const H5CompareOptions& o,
                   std::map<std::string, Entry>& entries) {
  AttributeVisit st{&o, object, &entries};
  hsize_t idx = 0;
  H5Aiterate2(obj, H5_INDEX_NAME, H5_ITER_INC, &idx, AddAttribute, &st);
}

herr_t AddObject(hid_t, const char* name, const H5L_info_t*, void* data) {
  auto* st = static_cast<VisitState*>(data);
  const std::string object = std::string("/") + name;
  if (Skipped(*st->options, object)) return 0;
  H5Handle obj(H5Oopen(st->file, object.c_str(), H5P_DEFAULT), CloseH5Object);
  if (!obj.ok()) return 0;  // a dangling link: not an object
  const bool dataset = H5Iget_type(obj.get()) == H5I_DATASET;
  (*st->entries)[object] = Entry{dataset ? Entry::kDataset : Entry::kGroup, object, ""};
  AddAttributes(obj.get(), object, *st->options, *st->entries);
  return 0;
}

std::map<std::string, Entry> Entries(hid_t file, const H5CompareOptions& o) {
  std::map<std::string, Entry> entries;
  {
    H5Handle root(H5Oopen(file, "/", H5P_DEFAULT), CloseH5Object);
    AddAttributes(root.get(), "/", o, entries);
  }
  VisitState st{&o, &entries, file};
  H5Lvisit(file, H5_INDEX_NAME, H5_ITER_INC, AddObject, &st);
  return entries;
}

Value ReadEntry(hid_t file, const Entry& e, const std::string& key, const std::string& path) {
  if (e.kind == Entry::kDataset) {
    H5Handle ds(H5Dopen2(file, e.object.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) throw H5Error(path + ": cannot open " + key);
    return ReadValue(ds.get(), true, key, path);
  }
  H5Handle a(H5Aopen_by_name(file, e.object.c_str(), e.attribute.c_str(), H5P_DEFAULT, H5P_DEFAULT),
             H5Aclose);
  if (!a.ok()) throw H5Error(path + ": cannot open " + key);
  return ReadValue(a.get(), false, key, path);
}

// Fills m with how a and b differ; returns false when they hold the same bits.
bool Differ(const Value& a, const Value& b, H5Mismatch& m) {
  if (a.type_class != b.type_class || a.type_size != b.type_size || a.is_signed != b.is_signed) {
    m.what = "types differ (" + a.TypeName() + " against " + b.TypeName() + ")";
    return true;
  }
  if (a.dims != b.dims) {
    m.what = "shapes differ (" + a.ShapeName() + " against " + b.ShapeName() + ")";
    return true;
  }
  if (a.bytes == b.bytes) return false;
  if (!a.Numeric()) {
    m.what = a.type_class == H5T_STRING ? "texts differ" : "values differ";
    return true;
  }
  m.what = "values differ";
  const std::size_t width = a.numbers.empty() ? 0 : a.bytes.size() / a.numbers.size();
  m.largest_difference = -1;
  for (std::size_t k = 0; k < a.numbers.size(); ++k) {
    if (std::memcmp(&a.bytes[k * width], &b.bytes[k * width], width) == 0) continue;
    ++m.elements_differing;
    const double d = std::abs(a.numbers[k] - b.numbers[k]);
    if (d > m.largest_difference || std::isnan(d)) {
      m.largest_difference = d;
      m.largest_at = k;
      m.value_a = a.numbers[k];
      m.value_b = b.numbers[k];
    }
  }
  return true;
}

}  // namespace

H5CompareOptions ResultCompareOptions() {
  H5CompareOptions o;
  o.skip_attributes = {"/@wall_time_s"};
  o.skip_groups = {"/timings"};
  return o;
}

H5Comparison CompareH5Files(const std::string& path_a, const std::string& path_b,
                            const H5CompareOptions& options) {
  SilenceHdf5();
  H5Handle fa(H5Fopen(path_a.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  H5Handle fb(H5Fopen(path_b.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  for (const auto* f : {&fa, &fb}) {
    if (!f->ok()) {
      throw H5Error("cannot open '" + (f == &fa ? path_a : path_b) +
                    "': not an HDF5 file, or a truncated one");
    }
  }
  const auto ea = Entries(fa.get(), options);
  const auto eb = Entries(fb.get(), options);
  std::map<std::string, const Entry*> all;
  for (const auto& [k, e] : ea) all[k] = &e;
  for (const auto& [k, e] : eb) all.emplace(k, &e);
  H5Comparison out;
  std::vector<H5Mismatch> others;
  for (const auto& [key, entry] : all) {
    ++out.entries_compared;
    H5Mismatch m;
    m.entry = key;
    m.is_dataset = entry->kind == Entry::kDataset;
    const auto ia = ea.find(key);
    const auto ib = eb.find(key);
    bool differs = true;
    if (ib == eb.end()) {
      m.what = "only in the first file";
    } else if (ia == ea.end()) {
      m.what = "only in the second file";
    } else if (ia->second.kind != ib->second.kind) {
      m.what = "a group in one file and a dataset in the other";
    } else if (entry->kind == Entry::kGroup) {
      differs = false;
    } else {
      differs = Differ(ReadEntry(fa.get(), ia->second, key, path_a),
                       ReadEntry(fb.get(), ib->second, key, path_b), m);
    }
    if (!differs) continue;
    (m.is_dataset ? out.mismatches : others).push_back(std::move(m));
  }
  for (auto& m : others) out.mismatches.push_back(std::move(m));
  return out;
}

std::string Describe(const H5Mismatch& m, const std::string& name_a, const std::string& name_b) {
  std::ostringstream os;
  os << m.entry << ": " << m.what;
  if (m.elements_differing > 0) {
    os.precision(17);
    os << "; " << m.elements_differing << " element(s) differ, the largest |difference| is "
       << m.largest_difference << " at element " << m.largest_at << " (" << m.value_a << " in "
       << name_a << ", " << m.value_b << " in " << name_b << ")";
  }
  return os.str();
}

}  // namespace riser::store
