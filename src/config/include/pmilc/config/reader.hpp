// Strict TOML configuration reader. Every problem becomes ONE line
//   config error: <file>: <key> = <value>: <what is allowed>
// thrown as ConfigError; mains print e.what() and exit 2.
// Keys that nobody asked for are errors too: call finish() once every section
// has been read (each reader records the keys it was asked about).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace pmilc::config {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An interval of allowed values, open or closed at each end.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  [[nodiscard]] static Range any() { return {}; }
  [[nodiscard]] static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  [[nodiscard]] static Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false, false}; }
  [[nodiscard]] static Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  [[nodiscard]] static Range open_closed(double lo, double hi) { return {lo, hi, true, false}; }
  [[nodiscard]] static Range at_least(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }
  [[nodiscard]] bool contains(double v) const noexcept;
  // e.g. "a number in (0, 6e+05] Pa"
  [[nodiscard]] std::string describe(std::string_view unit) const;
};

class TableReader;

// One parsed TOML file plus the record of which keys were read.
class Document {
 public:
  // Reads and parses a file: refuses a missing file, a directory, a file > 1 MiB,
  // non-UTF-8 bytes, a file without any key, and TOML syntax errors (incl. duplicate keys).
  [[nodiscard]] static Document load_file(const std::string& path);
  // Parses text; source_name stands in for the file name in messages.
  [[nodiscard]] static Document parse(std::string_view text, std::string source_name);

  [[nodiscard]] TableReader root() const;
  [[nodiscard]] const std::string& source_name() const noexcept;
  // The directory of the file ("" for parsed text): relative paths in the file resolve against it.
  [[nodiscard]] const std::string& base_dir() const noexcept;
  // Marks whole top-level sections as handled elsewhere (e.g. the daemon's [supervisor] in pmilc-sim).
  void ignore_sections(std::initializer_list<std::string_view> names) const;
  // Throws ConfigError for the first key (in file order) that nobody read.
  void finish() const;

  struct State;  // toml table + visited key paths (defined in reader.cpp)

 private:
  explicit Document(std::shared_ptr<State> s) : state_(std::move(s)) {}
  std::shared_ptr<State> state_;
};

// A view on one table of a Document, at a key path such as "controller.rcilc".
// Getters mark the key as read; a missing key returns the default.
class TableReader {
 public:
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] bool has(std::string_view key) const;
  // A finite number (TOML integer or float) in range; unit is for messages ("Pa", "m/s").
  [[nodiscard]] double number(std::string_view key, double default_value, const Range& range,
                              std::string_view unit) const;
  [[nodiscard]] double number(std::string_view key, const Range& range, std::string_view unit) const;  // required
  [[nodiscard]] std::optional<double> optional_number(std::string_view key, const Range& range,
                                                      std::string_view unit) const;
  [[nodiscard]] std::int64_t integer(std::string_view key, std::int64_t default_value, std::int64_t min,
                                     std::int64_t max) const;
  [[nodiscard]] bool boolean(std::string_view key, bool default_value) const;
  [[nodiscard]] std::string string(std::string_view key, std::string_view default_value) const;
  // One of the given words.
  [[nodiscard]] std::string choice(std::string_view key, std::string_view default_value,
                                   std::initializer_list<std::string_view> allowed) const;
  // An array of finite numbers in range (at least min_size of them).
  [[nodiscard]] std::vector<double> numbers(std::string_view key, const Range& range, std::string_view unit,
                                            std::size_t min_size = 0) const;
  // A sub-table (an empty view if absent; an error if the key is not a table).
  [[nodiscard]] TableReader table(std::string_view key) const;
  // An array of tables [[key]] (empty if absent).
  [[nodiscard]] std::vector<TableReader> tables(std::string_view key) const;
  // The value of a key as the file spells it, for messages ("(missing)" if absent).
  [[nodiscard]] std::string spelled(std::string_view key) const;
  // Throws "config error: <file>: <path.key> = <value>: <allowed>".
  [[noreturn]] void fail(std::string_view key, std::string_view allowed) const;
  // Fails if this table holds a key nobody read (recursively).
  void finish() const;

 private:
  friend class Document;
  TableReader(std::shared_ptr<Document::State> s, const void* table, std::string path)
      : state_(std::move(s)), table_(table), path_(std::move(path)) {}
  [[nodiscard]] std::string full(std::string_view key) const;
  [[nodiscard]] const void* node(std::string_view key) const;  // marks visited
  std::shared_ptr<Document::State> state_;
  const void* table_ = nullptr;  // const toml::table* (nullptr: absent table)
  std::string path_;
};

// Formats a double the way messages show it (shortest round-trip form).
[[nodiscard]] std::string format_number(double v);

}  // namespace pmilc::config
