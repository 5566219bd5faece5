// Versioned binary blobs for checkpoints: networks, optimisers, agents and run counters
// (little-endian raw values, a magic tag and format version up front, an FNV-1a checksum at
// the end). Readers throw core::RuntimeError naming what was being read.
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace mira::core {

// Appends fixed-width values to a blob; Finish() adds the checksum.
class BlobWriter {
 public:
  // Starts a blob with an 8-byte magic tag and a format version.
  BlobWriter(std::string_view magic, uint32_t version);

  void U8(uint8_t v) { Raw(&v, sizeof v); }
  void U32(uint32_t v) { Raw(&v, sizeof v); }
  void I32(int32_t v) { Raw(&v, sizeof v); }
  void U64(uint64_t v) { Raw(&v, sizeof v); }
  void F64(double v) { Raw(&v, sizeof v); }
  // A length-prefixed byte string (e.g. a nested blob).
  void String(std::string_view s) {
    U64(s.size());
    Raw(s.data(), s.size());
  }
  // Appends `bytes` bytes from `data`.
  void Raw(const void* data, size_t bytes);
  // The finished blob (checksum appended); the writer is spent afterwards.
  std::string Finish();

 private:
  std::string out_;
};

// Reads a blob written by BlobWriter, after checking its magic, checksum and version.
class BlobReader {
 public:
  // `what` names the blob in error messages ("network parameters", "Adam state").
  BlobReader(std::string_view blob, std::string_view magic, uint32_t max_version,
             std::string_view what);

  // The blob's format version (<= max_version).
  uint32_t version() const { return version_; }
  uint8_t U8();
  uint32_t U32();
  int32_t I32();
  uint64_t U64();
  double F64();
  // A String() value; refused when its length runs past the blob.
  std::string String();
  // Copies `bytes` bytes into `data`.
  void Raw(void* data, size_t bytes);
  // Throws unless every byte before the checksum was read (a longer blob is not ours).
  void ExpectEnd() const;
  // Throws a core::RuntimeError "<what>: <why>".
  [[noreturn]] void Fail(std::string_view why) const;

 private:
  std::string_view body_;  // without the checksum
  size_t pos_ = 0;
  uint32_t version_ = 0;
  std::string what_;
};

// Reads out.size() scalars stored `stored_bytes` wide (4 or 8) into out, converting between
// float and double so a blob written by one network type loads into the other.
template <typename T>
void ReadScalars(BlobReader& in, uint32_t stored_bytes, std::span<T> out) {
  if (stored_bytes == sizeof(T)) {
    in.Raw(out.data(), out.size() * sizeof(T));
  } else if (stored_bytes == sizeof(float)) {
    for (T& x : out) {
      float f;
      in.Raw(&f, sizeof f);
      x = static_cast<T>(f);
    }
  } else if (stored_bytes == sizeof(double)) {
    for (T& x : out) {
      double d;
      in.Raw(&d, sizeof d);
      x = static_cast<T>(d);
    }
  } else {
    in.Fail(fmt::format("unknown scalar width {}", stored_bytes));
  }
}

}  // namespace mira::core
