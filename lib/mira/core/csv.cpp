#include "mira/core/csv.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"

namespace mira::core {
namespace fs = std::filesystem;

namespace {

std::string JoinRow(std::span<const std::string> cells) {
  std::string line;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (i) line.push_back(',');
    line += CsvQuote(cells[i]);
  }
  line.push_back('\n');
  return line;
}

}  // namespace

std::string CsvQuote(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
  return out;
}

std::string CsvCell(double value) {
  if (std::isnan(value)) return "";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return fmt::format("{}", value);
}

std::string CsvCell(int64_t value) { return std::to_string(value); }

std::vector<std::string> ParseCsvLine(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back().push_back('"');
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cells.back().push_back(c);
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cells.emplace_back();
    } else if (c != '\n' && c != '\r') {
      cells.back().push_back(c);
    }
  }
  return cells;
}

CsvWriter::CsvWriter(fs::path path, std::vector<std::string> header, size_t rows)
    : path_(std::move(path)), header_(std::move(header)), rows_(rows) {}

CsvWriter::CsvWriter(CsvWriter&& other) noexcept
    : path_(std::move(other.path_)),
      header_(std::move(other.header_)),
      rows_(other.rows_),
      fd_(other.fd_) {
  other.fd_ = -1;
}

CsvWriter& CsvWriter::operator=(CsvWriter&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    header_ = std::move(other.header_);
    rows_ = other.rows_;
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

CsvWriter::~CsvWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void CsvWriter::Open() {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) throw RuntimeError("cannot open " + path_.string() + ": " + ErrnoText(errno));
}

CsvWriter CsvWriter::Create(const fs::path& path, std::vector<std::string> header) {
  MIRA_CHECK(!header.empty(), "a CSV file needs columns");
  WriteFileAtomic(path, JoinRow(header));
  CsvWriter writer(path, std::move(header), 0);
  writer.Open();
  return writer;
}

CsvWriter CsvWriter::Resume(const fs::path& path, std::vector<std::string> header,
                            std::optional<size_t> keep_rows) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    if (keep_rows && *keep_rows > 0) {
      throw RuntimeError(path.string() + ": file is missing but the checkpoint expects " +
                         std::to_string(*keep_rows) + " rows in it");
    }
    return Create(path, std::move(header));
  }
  const std::string text = ReadFile(path);
  const std::string expected_header = JoinRow(header);
  if (text.compare(0, expected_header.size(), expected_header) != 0) {
    const size_t eol = text.find('\n');
    throw RuntimeError(path.string() +
                       ": header differs from the columns this run writes (found '" +
                       text.substr(0, eol == std::string::npos ? 80 : std::min<size_t>(eol, 80)) +
                       "'); refusing to append to it");
  }
  // Keep complete lines only: a line without its newline is a torn write from a killed run.
  size_t pos = expected_header.size();
  size_t rows = 0;
  while (pos < text.size()) {
    const size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) break;
    if (keep_rows && rows == *keep_rows) break;
    pos = eol + 1;
    ++rows;
  }
  if (keep_rows && rows < *keep_rows) {
    throw RuntimeError(path.string() + ": has " + std::to_string(rows) +
                       " complete rows but the checkpoint expects " + std::to_string(*keep_rows) +
                       " (truncated file?)");
  }
  if (pos != text.size()) WriteFileAtomic(path, std::string_view(text).substr(0, pos));
  CsvWriter writer(path, std::move(header), rows);
  writer.Open();
  return writer;
}

void CsvWriter::WriteRow(std::span<const std::string> cells) {
  MIRA_CHECK(cells.size() == header_.size(), path_.string() + ": row width differs from header");
  MIRA_CHECK(fd_ >= 0, "CSV writer is closed");
  line_ = JoinRow(cells);
  size_t done = 0;
  while (done < line_.size()) {
    const ssize_t n = ::write(fd_, line_.data() + done, line_.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw RuntimeError("cannot write " + path_.string() + ": " + ErrnoText(errno));
    }
    done += static_cast<size_t>(n);
  }
  ++rows_;
}

}  // namespace mira::core
