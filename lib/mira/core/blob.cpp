#include "mira/core/blob.h"

#include <fmt/format.h>

#include <cstring>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/core/rng.h"

namespace mira::core {

namespace {

constexpr size_t kMagicBytes = 8;

// FNV-1a, 64 bits (the stream-name hash): catches truncation and bit rot, which is all a local
// checkpoint needs.
uint64_t Checksum(std::string_view data) { return HashName(data); }

}  // namespace

BlobWriter::BlobWriter(std::string_view magic, uint32_t version) {
  MIRA_CHECK(magic.size() == kMagicBytes, "blob magic must be 8 bytes");
  out_.append(magic);
  U32(version);
}

void BlobWriter::Raw(const void* data, size_t bytes) {
  out_.append(static_cast<const char*>(data), bytes);
}

std::string BlobWriter::Finish() {
  const uint64_t sum = Checksum(out_);
  U64(sum);
  return std::move(out_);
}

BlobReader::BlobReader(std::string_view blob, std::string_view magic, uint32_t max_version,
                       std::string_view what)
    : what_(what) {
  MIRA_CHECK(magic.size() == kMagicBytes, "blob magic must be 8 bytes");
  if (blob.size() < kMagicBytes + sizeof(uint32_t) + sizeof(uint64_t) ||
      blob.substr(0, kMagicBytes) != magic) {
    Fail(fmt::format("missing the tag \"{}\" (not a blob of this kind)", magic));
  }
  body_ = blob.substr(0, blob.size() - sizeof(uint64_t));
  uint64_t stored = 0;
  std::memcpy(&stored, blob.data() + body_.size(), sizeof stored);
  if (stored != Checksum(body_)) Fail("checksum mismatch (the blob is truncated or corrupt)");
  pos_ = kMagicBytes;
  version_ = U32();
  if (version_ == 0 || version_ > max_version) {
    Fail(fmt::format("format version {} is not one this build reads (1 to {})", version_,
                     max_version));
  }
}

void BlobReader::Raw(void* data, size_t bytes) {
  if (bytes > body_.size() - pos_) Fail(fmt::format("truncated at byte {}", pos_));
  std::memcpy(data, body_.data() + pos_, bytes);
  pos_ += bytes;
}

uint8_t BlobReader::U8() {
  uint8_t v;
  Raw(&v, sizeof v);
  return v;
}

uint32_t BlobReader::U32() {
  uint32_t v;
  Raw(&v, sizeof v);
  return v;
}

int32_t BlobReader::I32() {
  int32_t v;
  Raw(&v, sizeof v);
  return v;
}

uint64_t BlobReader::U64() {
  uint64_t v;
  Raw(&v, sizeof v);
  return v;
}

double BlobReader::F64() {
  double v;
  Raw(&v, sizeof v);
  return v;
}

std::string BlobReader::String() {
  const uint64_t size = U64();
  if (size > body_.size() - pos_) Fail(fmt::format("string of {} bytes runs past the end", size));
  std::string s(size, '\0');
  Raw(s.data(), size);
  return s;
}

void BlobReader::ExpectEnd() const {
  if (pos_ != body_.size()) {
    Fail(fmt::format("{} unexpected bytes after the data", body_.size() - pos_));
  }
}

void BlobReader::Fail(std::string_view why) const {
  throw RuntimeError(fmt::format("{}: {}", what_, why));
}

}  // namespace mira::core
