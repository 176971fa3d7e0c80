#include "demcal/common/toml_guard.hpp"

#include <algorithm>
#include <vector>

#include "demcal/common/printable.hpp"

namespace demcal::common {

TomlLimitError::TomlLimitError(const std::string& source, std::size_t line,
                               const std::string& detail)
    : std::runtime_error(source + ":" + std::to_string(line) + ": " + detail),
      line_(line),
      detail_(detail) {}

namespace {

// The lexer. Outside strings and comments it tracks whether it reads a key or a value, the open
// arrays and inline tables, and the depth of each (TomlLimits::max_depth). Strings are skipped
// with TOML's rules: escapes in basic strings, none in literal strings, and a multi-line string
// closed by the last three quotes of a run of three to five (`"""a"""""` holds a"").
class Scanner {
 public:
  Scanner(std::string_view text, std::string_view source, const TomlLimits& limits)
      : text_(text), source_(printable(source, 1024)), limits_(limits) {
    stack_.reserve(limits.max_depth + 1);  // every push is checked against max_depth
  }

  void run() {
    while (i_ < text_.size()) {
      const char c = text_[i_];
      if (c == '\n') {
        newline();
        ++i_;
        continue;
      }
      if (c == '#') {
        skip_comment();
        continue;
      }
      if (c == '"' || c == '\'') {
        skip_string(c);
        continue;
      }
      if (header_) {
        header_char(c);
      } else if (key_) {
        key_char(c);
      } else {
        value_char(c);
      }
      ++i_;
    }
    end_line();
  }

 private:
  enum class Kind : unsigned char { kArray, kInlineTable };
  struct Frame {
    Kind kind;
    std::size_t depth;  // depth of the values directly inside
  };

  [[noreturn]] void fail(const std::string& detail) const {
    throw TomlLimitError(source_, line_, detail);
  }

  void check_depth(std::size_t depth) const {
    if (depth > limits_.max_depth) {
      fail("TOML nesting depth exceeds the limit of " + std::to_string(limits_.max_depth) +
           " (each segment of a dotted key or [table] header and each open [ or { counts one)");
    }
  }

  // Depth of the keys being read: the header's at the top level, the inline table's inside one.
  [[nodiscard]] std::size_t key_base() const {
    return stack_.empty() ? header_depth_ : stack_.back().depth;
  }

  void start_key() {
    key_ = true;
    segments_ = 1;
  }

  void end_line() const {
    const std::size_t length = i_ - line_start_;
    if (length > limits_.max_line_bytes) {
      fail("line of " + std::to_string(length) + " bytes exceeds the limit of " +
           std::to_string(limits_.max_line_bytes) + " bytes");
    }
  }

  // At a line break outside a string or inside a multi-line one (i_ on the '\n').
  void newline() {
    end_line();
    ++line_;
    line_start_ = i_ + 1;
    if (stack_.empty() && !in_string_) {
      header_ = false;  // an unclosed header ends with its line (a syntax error for toml++)
      start_key();
    }
  }

  void skip_comment() {
    while (i_ < text_.size() && text_[i_] != '\n') {
      ++i_;
    }
  }

  [[nodiscard]] std::size_t run_length(char q) const {
    std::size_t n = 0;
    while (i_ + n < text_.size() && text_[i_ + n] == q) {
      ++n;
    }
    return n;
  }

  // i_ on the opening quote; leaves i_ after the closing one (or on the line break or at the end
  // of an unclosed single-line string: toml++ reports it).
  void skip_string(char q) {
    const bool basic = q == '"';
    const bool multi_line = run_length(q) >= 3;  // "" and '' are empty single-line strings
    i_ += multi_line ? 3 : 1;
    in_string_ = true;
    while (i_ < text_.size()) {
      const char c = text_[i_];
      if (c == '\n') {
        if (!multi_line) {
          break;
        }
        newline();
        ++i_;
      } else if (basic && c == '\\') {
        ++i_;  // the escaped byte, a line break included (line-ending backslash)
        if (i_ < text_.size()) {
          if (text_[i_] == '\n') {
            newline();
          }
          ++i_;
        }
      } else if (c == q) {
        if (!multi_line) {
          ++i_;
          break;
        }
        const std::size_t n = run_length(q);
        if (n >= 3) {
          i_ += std::min<std::size_t>(n, 5);  // up to two quotes of content, then the closing three
          break;
        }
        i_ += n;
      } else {
        ++i_;
      }
    }
    in_string_ = false;
  }

  // Between [ and ] of a table header ([[ and ]] of an array of tables).
  void header_char(char c) {
    if (c == '.') {
      check_depth(++header_depth_);
    } else if (c == ']') {
      header_ = false;
      start_key();  // the rest of the line: a second ']', a comment, or an error for toml++
    }
  }

  void key_char(char c) {
    switch (c) {
      case '[':
        if (stack_.empty()) {
          // A table header: at the start of a line for valid TOML; anywhere else it is a syntax
          // error, and counting it as a header never counts less.
          header_ = true;
          if (i_ + 1 < text_.size() && text_[i_ + 1] == '[') {
            ++i_;
          }
          header_depth_ = 1;
          check_depth(header_depth_);
        }
        break;
      case '.':
        check_depth(key_base() + ++segments_);
        break;
      case '=':
        key_ = false;
        value_depth_ = key_base() + segments_;
        check_depth(value_depth_);
        break;
      case '}':  // `{}` or a trailing comma
        close();
        break;
      default:
        break;
    }
  }

  void value_char(char c) {
    switch (c) {
      case '[':
      case '{': {
        const std::size_t depth = value_depth_ + 1;
        check_depth(depth);
        const Kind kind = c == '[' ? Kind::kArray : Kind::kInlineTable;
        stack_.push_back({kind, depth});
        if (kind == Kind::kArray) {
          value_depth_ = depth;
        } else {
          start_key();
        }
        break;
      }
      case ']':
      case '}':
        close();
        break;
      case ',':
        if (!stack_.empty()) {
          if (stack_.back().kind == Kind::kInlineTable) {
            start_key();
          } else {
            value_depth_ = stack_.back().depth;
          }
        }
        break;
      default:
        break;
    }
  }

  // A closing bracket: back to the value of the enclosing array, inline table or key. A bracket
  // that closes nothing open, or the other kind, is a syntax error where toml++ stops; popping
  // anyway changes the count only after that point.
  void close() {
    if (stack_.empty()) {
      return;
    }
    stack_.pop_back();
    key_ = false;
    if (!stack_.empty() && stack_.back().kind == Kind::kArray) {
      value_depth_ = stack_.back().depth;
    }
  }

  std::string_view text_;
  std::string source_;
  TomlLimits limits_;
  std::size_t i_ = 0;
  std::size_t line_ = 1;
  std::size_t line_start_ = 0;
  bool in_string_ = false;
  bool header_ = false;
  bool key_ = true;               // reading a key (else a value)
  std::size_t segments_ = 1;      // of the key being read
  std::size_t header_depth_ = 0;  // segments of the last header
  std::size_t value_depth_ = 0;   // depth of the value being read
  std::vector<Frame> stack_;
};

}  // namespace

void check_toml_text(std::string_view text, std::string_view source, const TomlLimits& limits) {
  if (text.size() > limits.max_bytes) {
    const auto head = text.substr(0, limits.max_bytes);
    const auto line = static_cast<std::size_t>(std::count(head.begin(), head.end(), '\n')) + 1;
    throw TomlLimitError(printable(source, 1024), line,
                         "TOML text of " + std::to_string(text.size()) +
                             " bytes exceeds the limit of " + std::to_string(limits.max_bytes) +
                             " bytes");
  }
  Scanner(text, source, limits).run();
}

}  // namespace demcal::common
