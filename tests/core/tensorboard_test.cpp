// TensorBoard event files: CRC-32C against its published check values, the TFRecord framing, and
// the file a writer leaves. (tests/scripts/tensorboard_test.py decodes a run's files with the
// protobuf library, independently of this code.)
#include "mira/core/tensorboard.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <string>

#include "mira/core/fs.h"
#include "support/process.h"

using namespace mira::core;

namespace {

uint32_t U32(const std::string& s, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

uint64_t U64(const std::string& s, size_t at) {
  uint64_t v = 0;
  std::memcpy(&v, s.data() + at, 8);
  return v;
}

}  // namespace

TEST_CASE("CRC-32C gives its published check values", "[core][tensorboard]") {
  CHECK(Crc32c("123456789") == 0xE3069283u);              // the CRC catalogue's check value
  CHECK(Crc32c(std::string(32, '\0')) == 0x8A9136AAu);    // RFC 3720, B.4: 32 bytes of zeros
  CHECK(Crc32c(std::string(32, '\xff')) == 0x62A8AB43u);  // RFC 3720, B.4: 32 bytes of 0xff
  const uint32_t c = Crc32c("abc");
  CHECK(MaskedCrc32c("abc") == ((c >> 15) | (c << 17)) + 0xa282ead8u);
}

TEST_CASE("a TFRecord frames its data with the length and both masked CRCs",
          "[core][tensorboard]") {
  const std::string data = "hello, tensorboard";
  const std::string r = TfRecord(data);
  REQUIRE(r.size() == 8 + 4 + data.size() + 4);
  CHECK(U64(r, 0) == data.size());
  CHECK(U32(r, 8) == MaskedCrc32c(r.substr(0, 8)));
  CHECK(r.substr(12, data.size()) == data);
  CHECK(U32(r, 12 + data.size()) == MaskedCrc32c(data));
}

TEST_CASE("a scalar event holds each value once and leaves NaN out", "[core][tensorboard]") {
  const std::vector<std::pair<std::string, double>> one = {{"a/b", 0.5}};
  const std::vector<std::pair<std::string, double>> with_nan = {{"a/b", 0.5}, {"c", std::nan("")}};
  CHECK(ScalarEvent(1.0, 7, one) == ScalarEvent(1.0, 7, with_nan));
  const std::string e = ScalarEvent(1.0, 300, one);
  // wall_time (tag 0x09, 8 bytes), step 300 (tag 0x10, varint ac 02), summary (tag 0x2a).
  REQUIRE(e.size() > 12);
  CHECK(static_cast<unsigned char>(e[0]) == 0x09);
  CHECK(static_cast<unsigned char>(e[9]) == 0x10);
  CHECK(static_cast<unsigned char>(e[10]) == 0xac);
  CHECK(static_cast<unsigned char>(e[11]) == 0x02);
  CHECK(static_cast<unsigned char>(e[12]) == 0x2a);
  CHECK(e.find("a/b") != std::string::npos);
}

TEST_CASE("an event file starts with the file version and appends whole records",
          "[core][tensorboard]") {
  mira::test::TempDir dir;
  std::filesystem::path file;
  {
    EventFileWriter w(dir / "tb");
    file = w.Path();
    const std::vector<std::pair<std::string, double>> s = {{"x", 1.0}};
    w.Write(2.0, 10, s);
    w.Write(3.0, 20, s);
  }
  CHECK(file.filename().string().rfind("events.out.tfevents.", 0) == 0);
  const std::string bytes = ReadFile(file);
  size_t at = 0;
  int records = 0;
  while (at < bytes.size()) {
    const uint64_t n = U64(bytes, at);
    REQUIRE(at + 16 + n <= bytes.size());
    CHECK(U32(bytes, at + 12 + n) == MaskedCrc32c(bytes.substr(at + 12, n)));
    if (records == 0) CHECK(bytes.substr(at + 12, n).find("brain.Event:2") != std::string::npos);
    at += 16 + n;
    ++records;
  }
  CHECK(records == 3);
  // A second writer in the same folder and second makes its own file.
  EventFileWriter again(dir / "tb");
  CHECK(again.Path() != file);
}
