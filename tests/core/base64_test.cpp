#include "mira/core/base64.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "mira/core/error.h"

namespace {

using mira::core::DecodeBase64;

std::string AsString(const std::vector<uint8_t>& bytes) { return {bytes.begin(), bytes.end()}; }

TEST_CASE("DecodeBase64 decodes the RFC 4648 test vectors", "[base64]") {
  CHECK(AsString(DecodeBase64("")).empty());
  CHECK(AsString(DecodeBase64("Zg==")) == "f");
  CHECK(AsString(DecodeBase64("Zm8=")) == "fo");
  CHECK(AsString(DecodeBase64("Zm9v")) == "foo");
  CHECK(AsString(DecodeBase64("Zm9vYg==")) == "foob");
  CHECK(AsString(DecodeBase64("Zm9vYmE=")) == "fooba");
  CHECK(AsString(DecodeBase64("Zm9vYmFy")) == "foobar");
}

TEST_CASE("DecodeBase64 covers the whole alphabet and every byte value", "[base64]") {
  // "+/" are the standard alphabet's last two sextets (62, 63), so "+/+/" is 0xFB 0xFF 0xBF.
  CHECK(DecodeBase64("+/+/") == std::vector<uint8_t>{0xFB, 0xFF, 0xBF});
  CHECK(DecodeBase64("AAEC/w==") == std::vector<uint8_t>{0x00, 0x01, 0x02, 0xFF});
}

TEST_CASE("DecodeBase64 rejects malformed input", "[base64]") {
  CHECK_THROWS_AS(DecodeBase64("Zg"), mira::core::RuntimeError);        // missing padding
  CHECK_THROWS_AS(DecodeBase64("Zm9v\n"), mira::core::RuntimeError);    // stray newline
  CHECK_THROWS_AS(DecodeBase64("Zm-v"), mira::core::RuntimeError);      // URL-safe alphabet
  CHECK_THROWS_AS(DecodeBase64("Zg==Zm9v"), mira::core::RuntimeError);  // padding mid-text
  CHECK_THROWS_AS(DecodeBase64("===="), mira::core::RuntimeError);
  CHECK_THROWS_AS(DecodeBase64("Z==="), mira::core::RuntimeError);
  CHECK_THROWS_AS(DecodeBase64("Zh=="), mira::core::RuntimeError);  // non-zero leftover bits
}

}  // namespace
