// TensorBoard event files, written without TensorFlow: TFRecord framing (length, masked CRC-32C
// of the length, data, masked CRC-32C of the data) around `Event` protocol buffers, as
// TensorBoard's event_file_writer writes them. The messages, from TensorBoard's published
// event.proto and summary.proto (only the fields used here):
//   Event   { double wall_time = 1; int64 step = 2; string file_version = 3; Summary summary = 5; }
//   Summary { repeated Value value = 1; }
//   Value   { string tag = 1; float simple_value = 2; }
// A run's tb/ folder holds one file per training session; TensorBoard reads them all.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace mira::core {

// CRC-32C (Castagnoli), as TFRecord uses it.
uint32_t Crc32c(std::string_view data);
// TFRecord's masked CRC: ((crc >> 15) | (crc << 17)) + 0xa282ead8.
uint32_t MaskedCrc32c(std::string_view data);
// One TFRecord: the framing around `data`.
std::string TfRecord(std::string_view data);

// The serialized Event of one step's scalars (tag, value); NaN values are left out.
std::string ScalarEvent(double wall_time, int64_t step,
                        std::span<const std::pair<std::string, double>> scalars);
// The serialized Event that starts a file (file_version "brain.Event:2").
std::string FileVersionEvent(double wall_time);

class EventFileWriter {
 public:
  // Creates `dir` and a new file in it, events.out.tfevents.<seconds>.<host>.<pid>.<n>, that
  // starts with the file-version event. Throws RuntimeError naming the file.
  explicit EventFileWriter(const std::filesystem::path& dir);
  EventFileWriter(EventFileWriter&& other) noexcept;
  EventFileWriter& operator=(EventFileWriter&&) = delete;
  EventFileWriter(const EventFileWriter&) = delete;
  ~EventFileWriter();
  // Appends one step's scalars in one write(2) call (a killed process leaves at worst a torn
  // last record, which TensorBoard's reader stops at).
  void Write(double wall_time, int64_t step,
             std::span<const std::pair<std::string, double>> scalars);
  const std::filesystem::path& Path() const { return path_; }

 private:
  void Append(const std::string& record);
  std::filesystem::path path_;
  int fd_ = -1;
};

}  // namespace mira::core
