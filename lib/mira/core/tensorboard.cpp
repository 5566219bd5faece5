#include "mira/core/tensorboard.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <ctime>

#include "mira/core/error.h"
#include "mira/core/fs.h"

namespace mira::core {
namespace {

// The reflected Castagnoli polynomial.
constexpr uint32_t kPoly = 0x82F63B78u;

constexpr std::array<uint32_t, 256> MakeTable() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ kPoly : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<uint32_t, 256> kTable = MakeTable();

void Varint(std::string& out, uint64_t v) {
  while (v >= 0x80) {
    out += static_cast<char>((v & 0x7F) | 0x80);
    v >>= 7;
  }
  out += static_cast<char>(v);
}

void Fixed(std::string& out, const void* bytes, size_t n) {
  // Protocol buffers and TFRecord are little-endian; so is every machine mira builds for.
  static_assert(std::endian::native == std::endian::little);
  out.append(static_cast<const char*>(bytes), n);
}

// A length-delimited field.
void Bytes(std::string& out, int field, std::string_view data) {
  Varint(out, static_cast<uint64_t>(field) << 3 | 2);
  Varint(out, data.size());
  out.append(data);
}

std::string EventHead(double wall_time, int64_t step) {
  std::string e;
  Varint(e, 1 << 3 | 1);  // wall_time: fixed64
  Fixed(e, &wall_time, 8);
  if (step != 0) {
    Varint(e, 2 << 3 | 0);  // step: varint (two's complement for negatives, as int64)
    Varint(e, static_cast<uint64_t>(step));
  }
  return e;
}

std::atomic<int> file_counter{0};

}  // namespace

uint32_t Crc32c(std::string_view data) {
  uint32_t c = 0xFFFFFFFFu;
  for (const unsigned char b : data) c = kTable[(c ^ b) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

uint32_t MaskedCrc32c(std::string_view data) {
  const uint32_t c = Crc32c(data);
  return ((c >> 15) | (c << 17)) + 0xa282ead8u;
}

std::string TfRecord(std::string_view data) {
  std::string out;
  const uint64_t length = data.size();
  std::string len;
  Fixed(len, &length, 8);
  out += len;
  const uint32_t len_crc = MaskedCrc32c(len);
  Fixed(out, &len_crc, 4);
  out.append(data);
  const uint32_t data_crc = MaskedCrc32c(data);
  Fixed(out, &data_crc, 4);
  return out;
}

std::string ScalarEvent(double wall_time, int64_t step,
                        std::span<const std::pair<std::string, double>> scalars) {
  std::string summary;
  for (const auto& [tag, value] : scalars) {
    if (std::isnan(value)) continue;
    std::string v;
    Bytes(v, 1, tag);
    Varint(v, 2 << 3 | 5);  // simple_value: fixed32
    const float f = static_cast<float>(value);
    Fixed(v, &f, 4);
    Bytes(summary, 1, v);
  }
  std::string e = EventHead(wall_time, step);
  Bytes(e, 5, summary);
  return e;
}

std::string FileVersionEvent(double wall_time) {
  std::string e = EventHead(wall_time, 0);
  Bytes(e, 3, "brain.Event:2");
  return e;
}

EventFileWriter::EventFileWriter(const std::filesystem::path& dir) {
  CreateDirectories(dir);
  char host[256] = "localhost";
  if (::gethostname(host, sizeof(host) - 1) != 0) std::strcpy(host, "localhost");
  host[sizeof(host) - 1] = '\0';
  const double now = static_cast<double>(std::time(nullptr));
  // The counter keeps two writers of one process and second apart.
  path_ = dir / ("events.out.tfevents." + std::to_string(static_cast<int64_t>(now)) + "." + host +
                 "." + std::to_string(::getpid()) + "." + std::to_string(file_counter++));
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd_ < 0) throw RuntimeError("cannot create " + path_.string() + ": " + ErrnoText(errno));
  Append(TfRecord(FileVersionEvent(now)));
}

EventFileWriter::EventFileWriter(EventFileWriter&& other) noexcept
    : path_(std::move(other.path_)), fd_(other.fd_) {
  other.fd_ = -1;
}

EventFileWriter::~EventFileWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void EventFileWriter::Write(double wall_time, int64_t step,
                            std::span<const std::pair<std::string, double>> scalars) {
  Append(TfRecord(ScalarEvent(wall_time, step, scalars)));
}

void EventFileWriter::Append(const std::string& record) {
  size_t done = 0;
  while (done < record.size()) {
    const ssize_t n = ::write(fd_, record.data() + done, record.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw RuntimeError("cannot write " + path_.string() + ": " + ErrnoText(errno));
    }
    done += static_cast<size_t>(n);
  }
}

}  // namespace mira::core
