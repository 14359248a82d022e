#include "truth_csv.hpp"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <sstream>

namespace bodyschema::firmware {

namespace {
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) {
    while (!field.empty() && (field.back() == '\r' || field.back() == ' ')) field.pop_back();
    out.push_back(field);
  }
  return out;
}
}  // namespace

bool read_truth_csv(const std::string& path, TruthLayout& out, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open";
    return false;
  }
  std::string line;
  if (!std::getline(in, line)) {
    error = path + ": empty; expected the header sensor,x_m,y_m[,z_m]";
    return false;
  }
  const auto header = split(line);
  int col_sensor = -1, col[3] = {-1, -1, -1};
  for (int k = 0; k < static_cast<int>(header.size()); ++k) {
    if (header[static_cast<std::size_t>(k)] == "sensor") col_sensor = k;
    if (header[static_cast<std::size_t>(k)] == "x_m") col[0] = k;
    if (header[static_cast<std::size_t>(k)] == "y_m") col[1] = k;
    if (header[static_cast<std::size_t>(k)] == "z_m") col[2] = k;
  }
  if (col_sensor < 0 || col[0] < 0 || col[1] < 0) {
    error = path + ":1: header needs the columns sensor, x_m and y_m (z_m for 3D)";
    return false;
  }
  out = TruthLayout{};
  out.dims = col[2] >= 0 ? 3 : 2;
  std::vector<std::vector<float>> rows;
  std::uint64_t number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line == "\r") continue;
    const auto f = split(line);
    const auto need = static_cast<std::size_t>(std::max({col_sensor, col[0], col[1], col[2]}));
    if (f.size() <= need) {
      error = path + ":" + std::to_string(number) + ": expected " + std::to_string(header.size()) +
              " fields, found " + std::to_string(f.size());
      return false;
    }
    unsigned sensor = 0;
    const std::string& s = f[static_cast<std::size_t>(col_sensor)];
    if (std::from_chars(s.data(), s.data() + s.size(), sensor).ec != std::errc{} ||
        sensor != rows.size()) {
      error = path + ":" + std::to_string(number) + ": sensor '" + s + "' should be " +
              std::to_string(rows.size()) + " (rows in sensor order, from 0)";
      return false;
    }
    std::vector<float> p;
    for (int k = 0; k < out.dims; ++k) {
      const std::string& v = f[static_cast<std::size_t>(col[k])];
      float x = 0.0f;
      try {
        std::size_t used = 0;
        x = std::stof(v, &used);
        if (used != v.size()) throw std::invalid_argument(v);
      } catch (const std::exception&) {
        error = path + ":" + std::to_string(number) + ": '" + v + "' is not a number";
        return false;
      }
      p.push_back(x);
    }
    rows.push_back(p);
  }
  if (rows.size() < 2) {
    error = path + ": needs at least two sensors";
    return false;
  }
  out.sensors = static_cast<std::uint16_t>(rows.size());
  for (const auto& r : rows) out.positions.insert(out.positions.end(), r.begin(), r.end());
  return true;
}

std::vector<float> project(const TruthLayout& truth, std::uint8_t dims) {
  std::vector<float> out(static_cast<std::size_t>(truth.sensors) * dims, 0.0f);
  for (std::size_t i = 0; i < truth.sensors; ++i) {
    for (std::size_t k = 0; k < dims && k < truth.dims; ++k) {
      out[i * dims + k] = truth.positions[i * truth.dims + k];
    }
  }
  return out;
}

}  // namespace bodyschema::firmware
