// Strict TOML reader over toml++: one-line errors, unknown-key detection.
#include "pmilc/config/reader.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <set>
#include <sstream>
#include <toml++/toml.h>

namespace pmilc::config {

namespace {

constexpr std::uintmax_t kMaxFileBytes = 1u << 20;  // 1 MiB: a scenario is a few kB; refuse anything huge

[[noreturn]] void throw_line(const std::string& source, std::string_view key, std::string_view value,
                             std::string_view allowed) {
  std::string msg = "config error: " + source + ": " + std::string(key) + " = " + std::string(value) + ": " +
                    std::string(allowed);
  for (char& c : msg)
    if (c == '\n' || c == '\r') c = ' ';  // the contract is ONE line
  throw ConfigError(msg);
}

// Position of the first byte that is not well-formed UTF-8, or npos.
std::size_t first_invalid_utf8(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t len = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) { ++i; continue; }
    if ((c & 0xE0) == 0xC0) { len = 2; cp = c & 0x1Fu; }
    else if ((c & 0xF0) == 0xE0) { len = 3; cp = c & 0x0Fu; }
    else if ((c & 0xF8) == 0xF0) { len = 4; cp = c & 0x07u; }
    else return i;
    if (i + len > s.size()) return i;
    for (std::size_t j = 1; j < len; ++j) {
      const auto cc = static_cast<unsigned char>(s[i + j]);
      if ((cc & 0xC0) != 0x80) return i;
      cp = (cp << 6) | (cc & 0x3Fu);
    }
    // overlong forms, surrogates, beyond U+10FFFF
    if ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) ||
        (cp >= 0xD800 && cp <= 0xDFFF) || cp > 0x10FFFF)
      return i;
    i += len;
  }
  return std::string_view::npos;
}

std::string line_col(std::string_view s, std::size_t pos) {
  std::size_t line = 1, col = 1;
  for (std::size_t i = 0; i < pos && i < s.size(); ++i) {
    if (s[i] == '\n') { ++line; col = 1; } else { ++col; }
  }
  return std::to_string(line) + ":" + std::to_string(col);
}

std::string spell_node(const toml::node& n) {
  if (n.is_table()) return "{table}";
  if (n.is_array_of_tables()) return "[[array of tables]]";
  if (const auto* f = n.as_floating_point()) return format_number(f->get());
  std::ostringstream os;
  n.visit([&](const auto& v) { os << v; });
  std::string s = os.str();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

}  // namespace

std::string format_number(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

bool Range::contains(double v) const noexcept {
  if (!std::isfinite(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::describe(std::string_view unit) const {
  // Built with append() (GCC 12 -O3 raises a false -Wrestrict on chained operator+ here).
  std::string out = "a ";
  const bool lo_inf = std::isinf(lo), hi_inf = std::isinf(hi);
  if (lo_inf && hi_inf) {
    out.append("finite number");
  } else if (hi_inf) {
    out.append("number ").append(lo_open ? "> " : ">= ").append(format_number(lo));
  } else if (lo_inf) {
    out.append("number ").append(hi_open ? "< " : "<= ").append(format_number(hi));
  } else {
    out.append("number in ").append(lo_open ? "(" : "[").append(format_number(lo)).append(", ");
    out.append(format_number(hi)).append(hi_open ? ")" : "]");
  }
  if (!unit.empty()) out.append(" ").append(unit);
  return out;
}

struct Document::State {
  std::string source;
  std::string base_dir;
  toml::table root;
  std::set<std::string> visited;  // full key paths that were read (or declared handled elsewhere)
};

Document Document::parse(std::string_view text, std::string source_name) {
  auto st = std::make_shared<State>();
  st->source = std::move(source_name);
  if (text.size() > kMaxFileBytes)
    throw_line(st->source, "(file)", std::to_string(text.size()) + " bytes", "at most 1 MiB (1048576 bytes)");
  if (const std::size_t bad = first_invalid_utf8(text); bad != std::string_view::npos)
    throw_line(st->source, "(file)", "byte at " + line_col(text, bad), "the file must be valid UTF-8");
  try {
    st->root = toml::parse(text, std::string_view(st->source));
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw_line(st->source + ":" + std::to_string(b.line) + ":" + std::to_string(b.column), "(syntax)",
               std::string(e.description()), "valid TOML (each key at most once)");
  }
  if (st->root.empty())
    throw_line(st->source, "(file)", "empty", "a scenario needs at least one table, e.g. [reference] and [controller]");
  return Document(std::move(st));
}

Document Document::load_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw_line(path, "(file)", "(missing)", "an existing, readable TOML file");
  if (fs::is_directory(status)) throw_line(path, "(file)", "a directory", "a regular TOML file");
  if (!fs::is_regular_file(status)) throw_line(path, "(file)", "not a regular file", "a regular TOML file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw_line(path, "(file)", "(unreadable)", "a readable TOML file");
  if (size > kMaxFileBytes)
    throw_line(path, "(file)", std::to_string(size) + " bytes", "at most 1 MiB (1048576 bytes)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw_line(path, "(file)", "(unreadable)", "a readable TOML file");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Document d = parse(text, path);
  d.state_->base_dir = fs::path(path).parent_path().string();
  return d;
}

TableReader Document::root() const { return TableReader(state_, &state_->root, ""); }
const std::string& Document::source_name() const noexcept { return state_->source; }
const std::string& Document::base_dir() const noexcept { return state_->base_dir; }

void Document::ignore_sections(std::initializer_list<std::string_view> names) const {
  std::function<void(const toml::node&, const std::string&)> mark = [&](const toml::node& n, const std::string& p) {
    state_->visited.insert(p);
    if (const auto* t = n.as_table())
      for (const auto& [k, v] : *t) mark(v, p + "." + std::string(k.str()));
  };
  for (std::string_view name : names)
    if (const toml::node* n = state_->root.get(name)) mark(*n, std::string(name));
}

void Document::finish() const { root().finish(); }

std::string TableReader::full(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

const void* TableReader::node(std::string_view key) const {
  state_->visited.insert(full(key));
  if (table_ == nullptr) return nullptr;
  return static_cast<const toml::table*>(table_)->get(key);
}

bool TableReader::has(std::string_view key) const {
  return table_ != nullptr && static_cast<const toml::table*>(table_)->contains(key);
}

std::string TableReader::spelled(std::string_view key) const {
  if (table_ == nullptr) return "(missing)";
  const toml::node* n = static_cast<const toml::table*>(table_)->get(key);
  return n ? spell_node(*n) : "(missing)";
}

void TableReader::fail(std::string_view key, std::string_view allowed) const {
  throw_line(state_->source, full(key), spelled(key), allowed);
}

std::optional<double> TableReader::optional_number(std::string_view key, const Range& range,
                                                   std::string_view unit) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return std::nullopt;
  double v = 0.0;
  if (const auto* i = n->as_integer()) v = static_cast<double>(i->get());
  else if (const auto* f = n->as_floating_point()) v = f->get();
  else fail(key, range.describe(unit) + " (got " + type_name(*n) + ")");
  if (!range.contains(v)) fail(key, range.describe(unit));
  return v;
}

double TableReader::number(std::string_view key, double default_value, const Range& range,
                           std::string_view unit) const {
  return optional_number(key, range, unit).value_or(default_value);
}

double TableReader::number(std::string_view key, const Range& range, std::string_view unit) const {
  const auto v = optional_number(key, range, unit);
  if (!v) fail(key, "required: " + range.describe(unit));
  return *v;
}

std::int64_t TableReader::integer(std::string_view key, std::int64_t default_value, std::int64_t min,
                                  std::int64_t max) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return default_value;
  const std::string allowed = "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  const auto* i = n->as_integer();
  if (!i) fail(key, allowed + " (got " + type_name(*n) + ")");
  if (i->get() < min || i->get() > max) fail(key, allowed);
  return i->get();
}

bool TableReader::boolean(std::string_view key, bool default_value) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return default_value;
  const auto* b = n->as_boolean();
  if (!b) fail(key, "true or false (got " + type_name(*n) + ")");
  return b->get();
}

std::string TableReader::string(std::string_view key, std::string_view default_value) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return std::string(default_value);
  const auto* s = n->as_string();
  if (!s) fail(key, "a string (got " + type_name(*n) + ")");
  return s->get();
}

std::string TableReader::choice(std::string_view key, std::string_view default_value,
                                std::initializer_list<std::string_view> allowed) const {
  std::string list = "one of";
  for (std::string_view a : allowed) list += " \"" + std::string(a) + "\"";
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return std::string(default_value);
  const auto* s = n->as_string();
  if (!s) fail(key, list + " (got " + type_name(*n) + ")");
  for (std::string_view a : allowed)
    if (s->get() == a) return s->get();
  fail(key, list);
}

std::vector<double> TableReader::numbers(std::string_view key, const Range& range, std::string_view unit,
                                         std::size_t min_size) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return {};
  const std::string allowed = "an array of at least " + std::to_string(min_size) + " numbers, each " +
                              range.describe(unit);
  const auto* arr = n->as_array();
  if (!arr) fail(key, allowed + " (got " + type_name(*n) + ")");
  std::vector<double> out;
  out.reserve(arr->size());
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::node& e = *arr->get(i);
    double v = 0.0;
    if (const auto* iv = e.as_integer()) v = static_cast<double>(iv->get());
    else if (const auto* fv = e.as_floating_point()) v = fv->get();
    else throw_line(state_->source, full(key) + "[" + std::to_string(i) + "]", spell_node(e), allowed);
    if (!range.contains(v))
      throw_line(state_->source, full(key) + "[" + std::to_string(i) + "]", spell_node(e), range.describe(unit));
    out.push_back(v);
  }
  if (out.size() < min_size) fail(key, allowed);
  return out;
}

TableReader TableReader::table(std::string_view key) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return TableReader(state_, nullptr, full(key));
  const auto* t = n->as_table();
  if (!t) fail(key, "a table [" + full(key) + "] (got " + type_name(*n) + ")");
  return TableReader(state_, t, full(key));
}

std::vector<TableReader> TableReader::tables(std::string_view key) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return {};
  const auto* arr = n->as_array();
  if (!arr || !arr->is_array_of_tables()) fail(key, "an array of tables [[" + full(key) + "]]");
  std::vector<TableReader> out;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string p = full(key) + "[" + std::to_string(i) + "]";
    state_->visited.insert(p);
    out.push_back(TableReader(state_, arr->get(i)->as_table(), p));
  }
  return out;
}

void TableReader::finish() const {
  if (table_ == nullptr) return;
  std::function<void(const toml::table&, const std::string&)> walk = [&](const toml::table& t,
                                                                         const std::string& prefix) {
    for (const auto& [k, v] : t) {
      const std::string p = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (!state_->visited.count(p)) {
        // Name the keys this table does know, to make the typo obvious.
        std::string known;
        const std::string stem = prefix.empty() ? "" : prefix + ".";
        for (const std::string& vk : state_->visited)
          if (vk.rfind(stem, 0) == 0 && vk.find('.', stem.size()) == std::string::npos &&
              vk.find('[', stem.size()) == std::string::npos)
            known += (known.empty() ? "" : ", ") + vk.substr(stem.size());
        throw_line(state_->source, p, spell_node(v),
                   "unknown key" + (known.empty() ? std::string() : " (known here: " + known + ")"));
      }
      if (const auto* sub = v.as_table()) walk(*sub, p);
      if (const auto* arr = v.as_array(); arr && arr->is_array_of_tables())
        for (std::size_t i = 0; i < arr->size(); ++i)
          walk(*arr->get(i)->as_table(), p + "[" + std::to_string(i) + "]");
    }
  };
  walk(*static_cast<const toml::table*>(table_), path_);
}

}  // namespace pmilc::config
