// A SAX handler that builds the DOM while tracking the byte offset of the lexer (through a counting
// iterator), so keys keep their line:column and duplicates and deep nesting are caught where they are.
#include "core/json_reader.h"

#include "core/error.h"

#include <iterator>
#include <vector>

namespace nebel {
namespace {

using nlohmann::json;

// Input iterator over the text that records how far the parser has read.
struct CountingIterator {
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;
  const char* p = nullptr;
  const char** furthest = nullptr;
  reference operator*() const { return *p; }
  CountingIterator& operator++() {
    ++p;
    if (p > *furthest) *furthest = p;
    return *this;
  }
  CountingIterator operator++(int) { CountingIterator t = *this; ++*this; return t; }
  bool operator==(const CountingIterator& o) const { return p == o.p; }
  bool operator!=(const CountingIterator& o) const { return p != o.p; }
};

std::string escapePointerToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

class Builder : public nlohmann::json_sax<json> {
 public:
  Builder(const std::string& text, const std::string& name, const char** furthest, JsonDocument& doc)
      : text_(text), name_(name), furthest_(furthest), doc_(doc) {}

  bool null() override { return value(json(nullptr)); }
  bool boolean(bool v) override { return value(json(v)); }
  bool number_integer(number_integer_t v) override { return value(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return value(json(v)); }
  bool number_float(number_float_t v, const string_t&) override { return value(json(v)); }
  bool string(string_t& v) override { return value(json(v)); }
  bool binary(binary_t&) override { return value(json()); }

  bool start_object(std::size_t) override { return open(json::object()); }
  bool end_object() override { stack_.pop_back(); return true; }
  bool start_array(std::size_t) override { return open(json::array()); }
  bool end_array() override { stack_.pop_back(); return true; }

  bool key(string_t& k) override {
    Frame& f = stack_.back();
    std::string pointer = f.pointer + "/" + escapePointerToken(k);
    // The lexer has just read the closing quote of the key: find its opening quote for the column.
    size_t end = size_t(*furthest_ - text_.data());
    size_t start = text_.rfind('"', end >= 2 ? end - 2 : 0);
    TextPosition pos = positionOfOffset(text_, start == std::string::npos ? end : start);
    if (f.node->contains(k))
      fail("{}:{}:{}: duplicate key '{}'", name_, pos.line, pos.column, k);
    doc_.keyPositions[pointer] = pos;
    f.pendingKey = k;
    return true;
  }

  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) override {
    TextPosition pos = positionOfOffset(text_, position > 0 ? position - 1 : 0);
    std::string what = ex.what();
    // nlohmann's messages read "[json.exception.parse_error.101] parse error at line 1, column 5: syntax error ...";
    // keep only the part after the position.
    size_t colon = what.find(": ", what.find("column"));
    std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    fail("{}:{}:{}: {}", name_, pos.line, pos.column, detail);
  }

  json result;

 private:
  struct Frame {
    json* node;
    std::string pointer;
    std::string pendingKey;
  };

  json* place(json&& v, std::string& pointer) {
    if (stack_.empty()) {
      result = std::move(v);
      pointer = "";
      return &result;
    }
    Frame& f = stack_.back();
    if (f.node->is_array()) {
      pointer = f.pointer + "/" + std::to_string(f.node->size());
      f.node->push_back(std::move(v));
      return &f.node->back();
    }
    pointer = f.pointer + "/" + escapePointerToken(f.pendingKey);
    json& slot = (*f.node)[f.pendingKey];
    slot = std::move(v);
    return &slot;
  }

  bool value(json&& v) {
    std::string pointer;
    place(std::move(v), pointer);
    return true;
  }

  bool open(json&& v) {
    if (int(stack_.size()) >= kMaxJsonDepth) {
      TextPosition pos = positionOfOffset(text_, size_t(*furthest_ - text_.data()) - 1);
      fail("{}:{}:{}: nesting deeper than {} levels", name_, pos.line, pos.column, kMaxJsonDepth);
    }
    std::string pointer;
    json* node = place(std::move(v), pointer);
    stack_.push_back({node, pointer, {}});
    return true;
  }

  const std::string& text_;
  const std::string& name_;
  const char** furthest_;
  JsonDocument& doc_;
  std::vector<Frame> stack_;
};

}  // namespace

TextPosition positionOfOffset(const std::string& text, size_t byteOffset) {
  TextPosition pos{1, 1};
  byteOffset = std::min(byteOffset, text.size());
  for (size_t i = 0; i < byteOffset; ++i) {
    if (text[i] == '\n') {
      ++pos.line;
      pos.column = 1;
    } else {
      ++pos.column;
    }
  }
  return pos;
}

std::string JsonDocument::where(const std::string& pointer) const {
  // A key set on the command line, or inside a value set there, is reported as that option.
  for (std::string p = pointer;; p = p.substr(0, p.rfind('/'))) {
    auto o = overrideLabels.find(p);
    if (o != overrideLabels.end()) return o->second;
    if (p.empty()) break;
  }
  auto it = keyPositions.find(pointer);
  if (it == keyPositions.end()) return name;
  return fmt::format("{}:{}:{}", name, it->second.line, it->second.column);
}

JsonDocument parseJson(const std::string& text, const std::string& name) {
  JsonDocument doc;
  doc.name = name;
  const char* furthest = text.data();
  CountingIterator begin{text.data(), &furthest};
  CountingIterator end{text.data() + text.size(), &furthest};
  Builder builder(text, name, &furthest, doc);
  json::sax_parse(begin, end, &builder, nlohmann::detail::input_format_t::json, true, /*ignore_comments=*/false);
  doc.root = std::move(builder.result);
  return doc;
}

}  // namespace nebel
