// SchemaTextSink: a SchemaSink that writes every published schema as SchemaText
// (schema_text.hpp) to a TextOutput, replacing the previous one: the output always holds
// the latest schema, and after Application::run() the final one. On QEMU the output is a
// host file written through semihosting (firmware/mps2_an386); the host's
// `bodyschema replay --dump` writes the same text to a file, so the two can be diffed.
//
// SchemaSnapshot has no last raw TDOA, so the sink reads it (and the configuration) from
// the estimator the snapshot came from.
//
// Memory: one line (SchemaText::kLineChars) on the stack during publish(); no heap.
// Cost per publish: O(n^2) lines, one TextOutput::write() each. Not interrupt-safe.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "app/schema_text.hpp"
#include "hal/schema_sink.hpp"

namespace bodyschema::firmware {

/// Where text goes: begin() starts a new document (truncating a file), write() appends,
/// end() finishes it (closes the file). Each returns false on failure.
class TextOutput {
 public:
  TextOutput(const TextOutput&) = delete;
  TextOutput& operator=(const TextOutput&) = delete;

  virtual bool begin() = 0;
  virtual bool write(std::string_view text) = 0;
  virtual bool end() = 0;

 protected:
  TextOutput() = default;
  ~TextOutput() = default;
};

/// Writes all of `text` to `output` as one document; false if any step failed.
inline bool write_schema_text(const SchemaText& text, TextOutput& output) {
  std::array<char, SchemaText::kLineChars> line{};
  if (!output.begin()) return false;
  bool ok = true;
  for (std::size_t k = 0; k < text.line_count() && ok; ++k) {
    const std::size_t length = text.line(k, line);
    ok = length > 0 && output.write(std::string_view(line.data(), length));
  }
  return output.end() && ok;
}

class SchemaTextSink final : public hal::SchemaSink {
 public:
  SchemaTextSink(TextOutput& output, const dsp::BodySchemaEstimator& estimator)
      : output_(output), estimator_(estimator) {}

  hal::PublishStatus publish(const hal::SchemaSnapshot& snapshot) override {
    if (!write_schema_text(SchemaText(snapshot, estimator_), output_)) {
      ++failures_;
      error_ = "cannot write the schema text (output not writable, or a line too long)";
      return hal::PublishStatus::error;
    }
    ++published_;
    return hal::PublishStatus::ok;
  }
  [[nodiscard]] const char* last_error() const override { return error_; }

  [[nodiscard]] std::uint64_t published() const { return published_; }
  [[nodiscard]] std::uint64_t failures() const { return failures_; }

 private:
  TextOutput& output_;
  const dsp::BodySchemaEstimator& estimator_;
  const char* error_ = "";
  std::uint64_t published_ = 0;
  std::uint64_t failures_ = 0;
};

}  // namespace bodyschema::firmware
