#include "hal/candump/candump_log.hpp"

#include <cerrno>
#include <cstring>

namespace bodyschema::hal::candump {

CandumpReader::~CandumpReader() { close(); }

void CandumpReader::close() {
  if (file_ != nullptr) std::fclose(file_);
  file_ = nullptr;
}

bool CandumpReader::open(const std::string& path) {
  close();
  path_ = path;
  line_ = 0;
  bad_lines_ = 0;
  file_ = path == "-" ? stdin : std::fopen(path.c_str(), "r");
  if (file_ == nullptr) {
    error_ = path + ": cannot open (" + std::strerror(errno) + ")";
    return false;
  }
  error_.clear();
  return true;
}

CandumpReader::Next CandumpReader::next(Record& out) {
  for (;;) {
    if (file_ == nullptr || std::fgets(buf_, sizeof buf_, file_) == nullptr) return Next::end;
    ++line_;
    const std::size_t len = std::strlen(buf_);
    if (len > 0 && buf_[len - 1] != '\n' && !std::feof(file_)) {
      int c = 0;
      while ((c = std::fgetc(file_)) != EOF && c != '\n') {
      }
      ++bad_lines_;
      status_ = LineStatus::bad_trailer;
      return Next::bad_line;
    }
    status_ = parse_line(std::string_view(buf_, len), out);
    if (status_ == LineStatus::ok) return Next::record;
    if (status_ == LineStatus::blank) continue;
    ++bad_lines_;
    return Next::bad_line;
  }
}

CandumpWriter::~CandumpWriter() { close(); }

bool CandumpWriter::open(const std::string& path, const std::string& iface) {
  close();
  if (path == "-") {
    attach(stdout, iface);
    return true;
  }
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    error_ = path + ": cannot write (" + std::strerror(errno) + ")";
    return false;
  }
  owned_ = true;
  std::snprintf(iface_, sizeof iface_, "%s", iface.c_str());
  return true;
}

void CandumpWriter::attach(std::FILE* stream, const std::string& iface) {
  close();
  file_ = stream;
  owned_ = false;
  std::snprintf(iface_, sizeof iface_, "%s", iface.c_str());
}

bool CandumpWriter::write(const can::CanFrame& frame, std::uint64_t t_us) {
  if (file_ == nullptr) return false;
  Record r;
  r.t_us = t_us;
  std::memcpy(r.iface, iface_, sizeof r.iface);
  r.frame = frame;
  char line[kMaxFormattedLine + 1];
  const std::size_t n = format_line(r, line, sizeof line);
  if (n == 0 || std::fwrite(line, 1, n, file_) != n) {
    error_ = "write failed";
    return false;
  }
  ++lines_;
  return true;
}

bool CandumpWriter::flush() { return file_ != nullptr && std::fflush(file_) == 0; }

void CandumpWriter::close() {
  if (file_ != nullptr) {
    if (owned_) {
      std::fclose(file_);
    } else {
      std::fflush(file_);
    }
  }
  file_ = nullptr;
  owned_ = false;
}

bool looks_like_candump(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return false;
  int c = 0;
  while ((c = std::fgetc(f)) != EOF && (c == ' ' || c == '\t' || c == '\n' || c == '\r')) {
  }
  std::fclose(f);
  return c == '(';
}

}  // namespace bodyschema::hal::candump
