#include "sextant/interchange/hdf5_writer.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "sextant/core/error.hpp"
#include "sextant/io/output.hpp"

namespace sextant {
namespace {
void check(herr_t rc, const std::string& what) {
  if (rc < 0) throw InputError("HDF5: " + what + " failed");
}
hid_t compressed_plist(int rank, const hsize_t* dims) {
  hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
  hsize_t chunk[2] = {std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 4096)), rank > 1 ? dims[1] : 1};
  if (rank > 1) chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 1u << 20) / std::max<hsize_t>(1, dims[1]));
  if (dims[0] > 0 && (rank == 1 || dims[1] > 0)) {
    H5Pset_chunk(plist, rank, chunk);
    H5Pset_deflate(plist, 4);
  }
  return plist;
}
}  // namespace

Hdf5File::Hdf5File(const std::string& path) : path_(path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by return codes
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_core(fapl, 1 << 20, 0);  // in memory, grown 1 MiB at a time, no backing store
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  if (f < 0) throw OutputError(path + ": cannot create HDF5 file (in memory)");
  file_ = f;
}

Hdf5File::~Hdf5File() {
  if (file_ >= 0) H5Fclose(static_cast<hid_t>(file_));  // in memory: nothing on disk to clean up
}

void Hdf5File::group(const std::string& name) {
  const hid_t g = H5Gcreate2(static_cast<hid_t>(file_), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw InputError("HDF5: cannot create group " + name);
  H5Gclose(g);
}

namespace {
// One compressed dataset of `type` from contiguous data.
void write_dataset(hid_t file, const std::string& name, hid_t type, const void* data, int rank, const hsize_t* dims) {
  const hid_t space = H5Screate_simple(rank, dims, nullptr);
  const hid_t plist = compressed_plist(rank, dims);
  const hid_t ds = H5Dcreate2(file, name.c_str(), type, space, H5P_DEFAULT, plist, H5P_DEFAULT);
  H5Pclose(plist);
  H5Sclose(space);
  if (ds < 0) throw InputError("HDF5: cannot create dataset " + name);
  const bool empty = dims[0] == 0 || (rank > 1 && dims[1] == 0);
  const herr_t rc = empty ? 0 : H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(ds);
  check(rc, "writing " + name);
}
}  // namespace

void Hdf5File::write(const std::string& name, const std::vector<double>& data, std::size_t rows, std::size_t cols,
                     const std::string& unit, bool matrix) {
  const hsize_t dims[2] = {rows, cols};
  write_dataset(static_cast<hid_t>(file_), name, H5T_NATIVE_DOUBLE, data.data(), cols > 1 || matrix ? 2 : 1, dims);
  if (!unit.empty()) attribute(name, "unit", unit);
}

void Hdf5File::write(const std::string& name, const std::vector<int64_t>& data, const std::string& unit) {
  const hsize_t dims[1] = {data.size()};
  write_dataset(static_cast<hid_t>(file_), name, H5T_NATIVE_INT64, data.data(), 1, dims);
  if (!unit.empty()) attribute(name, "unit", unit);
}

void Hdf5File::attribute(const std::string& object, const std::string& name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, std::max<std::size_t>(1, value.size()));
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate_by_name(static_cast<hid_t>(file_), object.c_str(), name.c_str(), type, space, H5P_DEFAULT,
                                    H5P_DEFAULT, H5P_DEFAULT);
  herr_t rc = -1;
  if (a >= 0) {
    rc = H5Awrite(a, type, value.c_str());
    H5Aclose(a);
  }
  H5Sclose(space);
  H5Tclose(type);
  check(rc, "attribute " + object + "@" + name);
}

void Hdf5File::attribute(const std::string& object, const std::string& name, double value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate_by_name(static_cast<hid_t>(file_), object.c_str(), name.c_str(), H5T_NATIVE_DOUBLE, space,
                                    H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  herr_t rc = -1;
  if (a >= 0) {
    rc = H5Awrite(a, H5T_NATIVE_DOUBLE, &value);
    H5Aclose(a);
  }
  H5Sclose(space);
  check(rc, "attribute " + object + "@" + name);
}

namespace {
void write_attribute(hid_t file, const std::string& object, const std::string& name, hid_t type, const void* data,
                     hsize_t n, bool scalar) {
  const hid_t space = scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr);
  const hid_t a = H5Acreate_by_name(file, object.c_str(), name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT,
                                    H5P_DEFAULT);
  herr_t rc = -1;
  if (a >= 0) {
    rc = H5Awrite(a, type, data);
    H5Aclose(a);
  }
  H5Sclose(space);
  check(rc, "attribute " + object + "@" + name);
}
}  // namespace

void Hdf5File::attribute(const std::string& object, const std::string& name, int64_t value) {
  write_attribute(static_cast<hid_t>(file_), object, name, H5T_NATIVE_INT64, &value, 1, true);
}

void Hdf5File::attribute(const std::string& object, const std::string& name, const std::vector<double>& value) {
  write_attribute(static_cast<hid_t>(file_), object, name, H5T_NATIVE_DOUBLE, value.data(), value.size(), false);
}

void Hdf5File::attribute(const std::string& object, const std::string& name, const std::vector<uint64_t>& value) {
  write_attribute(static_cast<hid_t>(file_), object, name, H5T_NATIVE_UINT64, value.data(), value.size(), false);
}

void Hdf5File::close() {
  if (file_ < 0) return;
  const hid_t f = static_cast<hid_t>(file_);
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flushing " + path_);
  const ssize_t n = H5Fget_file_image(f, nullptr, 0);
  if (n < 0) throw OutputError(path_ + ": HDF5 file image not available");
  std::string image(static_cast<std::size_t>(n), '\0');
  if (H5Fget_file_image(f, image.data(), image.size()) != n) throw OutputError(path_ + ": HDF5 file image incomplete");
  file_ = -1;
  if (H5Fclose(f) < 0) throw OutputError(path_ + ": closing the HDF5 file (in memory) failed");
  write_file_atomic(path_, image);
}
}  // namespace sextant
