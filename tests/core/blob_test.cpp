// Checkpoint blobs: a round trip of every field kind, and the checks a reader makes before it
// trusts one: the magic tag, the checksum over every byte before it, the format version (a
// newer one is refused), truncation, and bytes left over after the data.
#include "mira/core/blob.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

using mira::core::BlobReader;
using mira::core::BlobWriter;

namespace {

constexpr std::string_view kMagic{"mira.tst", 8};

// A blob of version `version` holding a U32, a double and a string.
std::string Sample(uint32_t version) {
  BlobWriter out(kMagic, version);
  out.U32(7);
  out.F64(0.25);
  out.String("seven");
  return out.Finish();
}

}  // namespace

TEST_CASE("a blob round-trips its fields and reports its version", "[core][blob]") {
  const std::string blob = Sample(2);
  // 8 magic + 4 version + 4 + 8 + (8 + 5) + 8 checksum.
  CHECK(blob.size() == 45u);
  BlobReader in(blob, kMagic, 3, "test blob");
  CHECK(in.version() == 2u);
  CHECK(in.U32() == 7u);
  CHECK(in.F64() == 0.25);
  CHECK(in.String() == "seven");
  CHECK_NOTHROW(in.ExpectEnd());
}

TEST_CASE("a blob with any byte changed fails its checksum", "[core][blob]") {
  const std::string blob = Sample(1);
  for (size_t i = 8; i < blob.size(); ++i) {
    INFO("byte " << i);
    std::string bad = blob;
    bad[i] = static_cast<char>(bad[i] ^ 0x10);
    CHECK_THROWS_WITH(BlobReader(bad, kMagic, 1, "test blob"),
                      Catch::Contains("test blob") && Catch::Contains("checksum"));
  }
  // A truncated blob too (its last 8 bytes are no longer the checksum of the rest).
  CHECK_THROWS_WITH(BlobReader(blob.substr(0, blob.size() - 3), kMagic, 1, "test blob"),
                    Catch::Contains("checksum"));
}

TEST_CASE("a blob with another tag is refused before its checksum", "[core][blob]") {
  CHECK_THROWS_WITH(BlobReader(Sample(1), std::string_view("mira.adm", 8), 1, "Adam state"),
                    Catch::Contains("Adam state") && Catch::Contains("missing the tag"));
  CHECK_THROWS_WITH(BlobReader("short", kMagic, 1, "test blob"),
                    Catch::Contains("missing the tag"));
}

TEST_CASE("a blob of a newer format version is refused and an older one read", "[core][blob]") {
  const std::string v3 = Sample(3);
  CHECK_THROWS_WITH(BlobReader(v3, kMagic, 2, "test blob"),
                    Catch::Contains("format version 3") && Catch::Contains("1 to 2"));
  CHECK(BlobReader(v3, kMagic, 3, "test blob").version() == 3u);
  CHECK(BlobReader(Sample(1), kMagic, 3, "test blob").version() == 1u);
  // Version 0 is no format: refused even with a valid checksum.
  CHECK_THROWS_WITH(BlobReader(Sample(0), kMagic, 3, "test blob"),
                    Catch::Contains("format version 0"));
}

TEST_CASE("a blob read past its end or with bytes left over is refused", "[core][blob]") {
  const std::string blob = Sample(1);
  {
    BlobReader in(blob, kMagic, 1, "test blob");
    in.U32();
    in.F64();
    // The string's length (8 bytes), then 5 bytes: a second U64 runs past the end.
    CHECK(in.U64() == 5u);
    CHECK_THROWS_WITH(in.U64(), Catch::Contains("truncated at byte 32"));
  }
  {
    // Everything but the string read: 13 bytes are left, which ExpectEnd refuses.
    BlobReader in(blob, kMagic, 1, "test blob");
    in.U32();
    in.F64();
    CHECK_THROWS_WITH(in.ExpectEnd(), Catch::Contains("13 unexpected bytes"));
  }
  {
    BlobReader in(blob, kMagic, 1, "test blob");
    in.U32();
    in.F64();
    in.String();
    CHECK_NOTHROW(in.ExpectEnd());
    CHECK_THROWS_WITH(in.U8(), Catch::Contains("truncated"));
  }
}
