// Append-only CSV logs: a fixed header written once, one flushed row at a time.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace mira::core {

// Writes rows to a CSV file. The header is written with the file (atomically); each row goes out
// in one write(2) call, so a killed process leaves at worst one torn last line, which Resume
// repairs.
class CsvWriter {
 public:
  // Starts `path` afresh with `header` (replacing any file there).
  static CsvWriter Create(const std::filesystem::path& path, std::vector<std::string> header);
  // Continues `path`: its header must equal `header` (else RuntimeError naming the file); keeps
  // the first `keep_rows` complete rows (all when nullopt) and drops a torn last line. A missing
  // file is created.
  static CsvWriter Resume(const std::filesystem::path& path, std::vector<std::string> header,
                          std::optional<size_t> keep_rows);

  CsvWriter(CsvWriter&& other) noexcept;
  CsvWriter& operator=(CsvWriter&& other) noexcept;
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  ~CsvWriter();

  // Appends one row (cells already formatted; they are quoted here when needed).
  void WriteRow(std::span<const std::string> cells);
  // Data rows in the file (header excluded).
  size_t Rows() const { return rows_; }
  const std::vector<std::string>& Header() const { return header_; }
  const std::filesystem::path& Path() const { return path_; }

 private:
  CsvWriter(std::filesystem::path path, std::vector<std::string> header, size_t rows);
  void Open();

  std::filesystem::path path_;
  std::vector<std::string> header_;
  size_t rows_ = 0;
  int fd_ = -1;
  std::string line_;  // reused row buffer
};

// A cell for a double: shortest text that reads back to the same value; "" for NaN (not
// applicable), "inf"/"-inf" for infinities.
std::string CsvCell(double value);
std::string CsvCell(int64_t value);
// A cell for text: quoted (with doubled quotes) when it holds a comma, quote or newline.
std::string CsvQuote(const std::string& text);

// Splits one CSV line into cells, honouring quotes. For tests and readers of our own files.
std::vector<std::string> ParseCsvLine(const std::string& line);

}  // namespace mira::core
