#pragma once
// A numeric CSV table read whole into columns (header row = column names,
// empty field = NaN), for the plotting tool.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace telemill::plot {

class CsvTable {
 public:
  // Throws std::runtime_error("<file>:<line>: <what>").
  static CsvTable load(const std::filesystem::path& file);

  bool has(const std::string& column) const { return index_.count(column) != 0; }
  // Throws std::runtime_error naming the file and the missing column.
  const std::vector<double>& col(const std::string& column) const;
  std::size_t rows() const { return columns_.empty() ? 0 : columns_.front().size(); }

 private:
  std::string source_;
  std::map<std::string, std::size_t> index_;
  std::vector<std::vector<double>> columns_;
};

}  // namespace telemill::plot
