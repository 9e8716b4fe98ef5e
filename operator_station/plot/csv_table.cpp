#include "telemill/plot/csv_table.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace telemill::plot {

CsvTable CsvTable::load(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open");
  CsvTable t;
  t.source_ = file.string();
  std::string line;
  std::size_t line_no = 0;
  auto fields = [](const std::string& l) {
    std::vector<std::string_view> f;
    std::size_t start = 0;
    const std::string_view v(l);
    while (true) {
      const auto c = v.find(',', start);
      f.push_back(v.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
      if (c == std::string_view::npos) break;
      start = c + 1;
    }
    return f;
  };
  if (!std::getline(in, line)) throw std::runtime_error(t.source_ + ":1: empty file, no header");
  ++line_no;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const auto head = fields(line);
  for (std::size_t i = 0; i < head.size(); ++i) t.index_[std::string(head[i])] = i;
  t.columns_.assign(head.size(), {});
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto f = fields(line);
    if (f.size() != head.size()) {
      throw std::runtime_error(t.source_ + ":" + std::to_string(line_no) + ": " + std::to_string(f.size()) +
                               " fields, header has " + std::to_string(head.size()));
    }
    for (std::size_t i = 0; i < f.size(); ++i) {
      double v = std::numeric_limits<double>::quiet_NaN();
      if (!f[i].empty()) {
        const auto r = std::from_chars(f[i].data(), f[i].data() + f[i].size(), v);
        if (r.ec != std::errc{} || r.ptr != f[i].data() + f[i].size()) {
          throw std::runtime_error(t.source_ + ":" + std::to_string(line_no) + ": column '" + std::string(head[i]) +
                                   "': not a number");
        }
      }
      t.columns_[i].push_back(v);
    }
  }
  return t;
}

const std::vector<double>& CsvTable::col(const std::string& column) const {
  const auto it = index_.find(column);
  if (it == index_.end()) throw std::runtime_error(source_ + ": no column '" + column + "'");
  return columns_[it->second];
}

}  // namespace telemill::plot
