#pragma once
// Binary (de)serialisation of plain state for checkpoints: trivially copyable values,
// vectors and deques of them, strings. Same machine and build only (a checkpoint is not
// an exchange format); the header carries a magic number and a format version.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <deque>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "sextant/core/error.hpp"

namespace sextant {
/// FNV-1a, 64 bits: the checksum of a checkpoint's payload and the hash behind the
/// fingerprint of what wrote it (not cryptographic: it catches corruption, not forgery).
inline uint64_t fnv1a(std::string_view data, uint64_t h = 0xcbf29ce484222325ull) {
  for (const unsigned char c : data) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    buf_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<uint64_t>(v.size());
    if (!v.empty()) buf_.append(reinterpret_cast<const char*>(v.data()), sizeof(T) * v.size());
  }
  template <class T>
  void deq(const std::deque<T>& v) {
    vec(std::vector<T>(v.begin(), v.end()));
  }
  void str(const std::string& s) {
    pod<uint64_t>(s.size());
    buf_ += s;
  }
  /// Any object with operator<< (random engines).
  template <class T>
  void text(const T& v) {
    std::ostringstream o;
    o << v;
    str(o.str());
  }
  const std::string& data() const { return buf_; }

 private:
  std::string buf_;
};

class Reader {
 public:
  /// Reads from `data`, which must outlive the reader (no copy of a large checkpoint).
  explicit Reader(std::string_view data) : buf_(data) {}
  template <class T>
  void pod(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T));
    std::memcpy(&v, buf_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
  }
  template <class T>
  void vec(std::vector<T>& v) {
    uint64_t n = 0;
    pod(n);
    // n * sizeof(T) may wrap around for a corrupt n (the checkpoint fuzzer's find: a
    // vector of 2^62 doubles passed the size check and ended in std::length_error).
    if (n > (buf_.size() - pos_) / sizeof(T)) throw InputError("checkpoint is truncated or corrupt");
    v.resize(n);
    if (n) std::memcpy(v.data(), buf_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  template <class T>
  void deq(std::deque<T>& d) {
    std::vector<T> v;
    vec(v);
    d.assign(v.begin(), v.end());
  }
  void str(std::string& s) {
    uint64_t n = 0;
    pod(n);
    need(n);
    s.assign(buf_.data() + pos_, n);
    pos_ += n;
  }
  template <class T>
  void text(T& v) {
    std::string s;
    str(s);
    std::istringstream i(s);
    if (!(i >> v)) throw InputError("checkpoint is corrupt (a random-number generator's state does not parse)");
  }
  bool done() const { return pos_ == buf_.size(); }
  std::size_t remaining() const { return buf_.size() - pos_; }

 private:
  void need(uint64_t n) const {
    if (n > buf_.size() - pos_) throw InputError("checkpoint is truncated or corrupt");
  }
  std::string_view buf_;
  std::size_t pos_ = 0;
};

/// One routine for both directions of a checkpoint: a state's `transfer(Archive&)`
/// lists its fields once, and the archive either writes them or reads them back, so
/// the write and the read cannot drift apart.
class Archive {
 public:
  explicit Archive(Writer& w) : w_(&w) {}
  explicit Archive(Reader& r) : r_(&r) {}
  bool reading() const { return r_ != nullptr; }
  template <class T>
  void pod(T& v) {
    if (r_) r_->pod(v); else w_->pod(v);
  }
  template <class T>
  void vec(std::vector<T>& v) {
    if (r_) r_->vec(v); else w_->vec(v);
  }
  template <class T>
  void deq(std::deque<T>& v) {
    if (r_) r_->deq(v); else w_->deq(v);
  }
  void str(std::string& s) {
    if (r_) r_->str(s); else w_->str(s);
  }
  template <class T>
  void text(T& v) {
    if (r_) r_->text(v); else w_->text(v);
  }
  /// A count that must match on reading (the scenario fixes it): written as is, checked
  /// when read, with `what` in the error.
  /// A count read from the checkpoint of items that take at least `bytes_each` bytes
  /// each: refused when the rest of the checkpoint cannot hold them (before anything is
  /// allocated for them).
  void check_count(uint64_t n, std::size_t bytes_each, const char* what) const {
    if (r_ && n > r_->remaining() / std::max<std::size_t>(1, bytes_each))
      throw InputError(std::string("checkpoint is corrupt (") + what + ": more than it holds)");
  }
  void expect(uint64_t n, const char* what) {
    uint64_t m = n;
    pod(m);
    if (m != n) throw InputError(std::string("checkpoint: ") + what + " differs from the scenario's");
  }

 private:
  Writer* w_ = nullptr;
  Reader* r_ = nullptr;
};
}  // namespace sextant
