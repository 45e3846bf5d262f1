#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace sextant {
/// Minimal HDF5 writer over the C library: a file of named groups and double/int64
/// datasets (1-D or 2-D), gzip-compressed and chunked, plus string and number
/// attributes. The file is built in memory (HDF5's core driver) and written on close()
/// by write_file_atomic: a reader never sees half a file, and a full disk is an
/// OutputError of sextant's own, never a half-closed file inside the HDF5 library
/// (which the library then closed again at exit, and crashed).
class Hdf5File {
 public:
  explicit Hdf5File(const std::string& path);
  ~Hdf5File();
  Hdf5File(const Hdf5File&) = delete;
  Hdf5File& operator=(const Hdf5File&) = delete;
  void group(const std::string& name);
  /// rows x cols, row-major; a 1-D dataset when cols = 1 unless matrix is set.
  void write(const std::string& name, const std::vector<double>& data, std::size_t rows, std::size_t cols,
             const std::string& unit, bool matrix = false);
  void write(const std::string& name, const std::vector<int64_t>& data, const std::string& unit);
  void attribute(const std::string& object, const std::string& name, const std::string& value);
  void attribute(const std::string& object, const std::string& name, double value);
  void attribute(const std::string& object, const std::string& name, int64_t value);
  /// A 1-D array attribute (openPMD's unitDimension, a constant record's shape).
  void attribute(const std::string& object, const std::string& name, const std::vector<double>& value);
  void attribute(const std::string& object, const std::string& name, const std::vector<uint64_t>& value);
  /// Closes the file and moves it into place.
  void close();

 private:
  std::string path_;
  long long file_ = -1;
};
}  // namespace sextant
