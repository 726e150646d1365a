#include <algorithm>
#include <array>
#include <cctype>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>
#include <vector>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/mesh_file_check.hpp>

namespace nlgeo {
namespace {

using std::string_view;

/// Throws the InputError of a file: "mesh file 'NAME' WHAT".
[[noreturn]] void fail(const std::string& name, const std::string& what) { throw InputError("mesh file '" + name + "' " + what); }

std::string at_line(std::size_t line) { return "line " + std::to_string(line) + ": "; }

/// "1 triangle", "3 triangles"; "1 vertex", "3 vertices".
std::string count_of(std::int64_t n, const std::string& one, const std::string& many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

// ---- Encodings ----------------------------------------------------------------------------------

template <std::size_t N>
bool starts_with(const std::string& bytes, const unsigned char (&prefix)[N]) {
  return bytes.size() >= N && std::memcmp(bytes.data(), prefix, N) == 0;
}

constexpr unsigned char kUtf32Le[] = {0xFF, 0xFE, 0x00, 0x00}, kUtf32Be[] = {0x00, 0x00, 0xFE, 0xFF};
constexpr unsigned char kUtf16Le[] = {0xFF, 0xFE}, kUtf16Be[] = {0xFE, 0xFF}, kUtf8[] = {0xEF, 0xBB, 0xBF};

/// UTF-16 and UTF-32 text, with a byte-order mark or recognisable by its zero bytes (ASCII text
/// in UTF-16 has a zero in every other byte): such a file is text the readers cannot see.
void reject_wide_text(const std::string& bytes, const std::string& name) {
  const char* encoding = nullptr;
  if (starts_with(bytes, kUtf32Le) || starts_with(bytes, kUtf32Be))
    encoding = "UTF-32";
  else if (starts_with(bytes, kUtf16Le) || starts_with(bytes, kUtf16Be))
    encoding = "UTF-16";
  if (encoding == nullptr && bytes.size() >= 8) {
    const std::size_t n = std::min<std::size_t>(bytes.size() & ~std::size_t{1}, 256);
    std::size_t zero_even = 0, zero_odd = 0, text_even = 0, text_odd = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto c = static_cast<unsigned char>(bytes[i]);
      const bool text = c == '\n' || c == '\r' || c == '\t' || (c >= 0x20 && c < 0x7F);
      (i % 2 == 0 ? zero_even : zero_odd) += c == 0 ? 1 : 0;
      (i % 2 == 0 ? text_even : text_odd) += text ? 1 : 0;
    }
    if ((zero_odd == n / 2 && text_even == n / 2) || (zero_even == n / 2 && text_odd == n / 2)) encoding = "UTF-16";
  }
  if (encoding != nullptr)
    fail(name, std::string("is ") + encoding + " text, which mesh readers do not read; save it as UTF-8 (or ASCII) text and load it again");
}

/// Removes a UTF-8 byte-order mark (assimp 5.2 has over-read on it); returns its length.
std::size_t strip_utf8_bom(std::string& bytes) {
  if (!starts_with(bytes, kUtf8)) return 0;
  bytes.erase(0, 3);
  return 3;
}

/// A text format must be text: a NUL or another control byte means a binary file (or a
/// wrong extension). Checks bytes [begin, end).
/// `shift` is added to offsets in the message (the bytes of a stripped byte-order mark).
void reject_binary_bytes(const std::string& bytes, std::size_t begin, std::size_t end, const std::string& name, const char* format,
                         std::size_t shift = 0) {
  for (std::size_t i = begin; i < std::min(end, bytes.size()); ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    // Control bytes other than blanks; 0x1A (an old DOS end-of-file mark) is tolerated.
    if (c < 0x20 && c != '\n' && c != '\r' && c != '\t' && c != '\f' && c != '\v' && c != 0x1A) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", c);
      fail(name, std::string("is not a text file (byte ") + hex + " at offset " + std::to_string(i + shift) + "), but " + format +
                     " files are text; is it a binary file with the wrong extension?");
    }
  }
}

// ---- Lines and tokens ---------------------------------------------------------------------------

/// The lines of a text, each without its '\n' and a trailing '\r', with 1-based numbers.
class Lines {
 public:
  Lines(const std::string& bytes, std::size_t begin) : text_(bytes), pos_(begin) {}
  bool next(string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = std::min(text_.find('\n', pos_), text_.size());
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++number_;
    return true;
  }
  /// The next line that holds something besides blanks and a `comment` (e.g. '#') tail.
  bool next_content(string_view& line, char comment) {
    while (next(line)) {
      if (comment != '\0') line = line.substr(0, std::min(line.find(comment), line.size()));
      if (line.find_first_not_of(" \t\f\v") != string_view::npos) return true;
    }
    return false;
  }
  std::size_t number() const { return number_; }
  /// Bytes from the end of the last line returned to the end of the text.
  std::size_t remaining() const { return pos_ >= text_.size() ? 0 : text_.size() - pos_; }
  std::size_t offset() const { return std::min(pos_, text_.size()); }

 private:
  string_view text_;
  std::size_t pos_;
  std::size_t number_ = 0;
};

/// Splits a line at blanks into `out` (reused between lines, so no allocation per line).
void split(string_view line, std::vector<string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\f' || line[i] == '\v')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\f' && line[j] != '\v') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
}

enum class Number { ok, not_a_number, not_finite, beyond_single };

/// Reads a decimal number (C locale, an optional leading '+'). Values that underflow are fine.
Number read_number(string_view token, double& value) {
  if (token.size() > 1 && token[0] == '+' && token[1] != '-') token.remove_prefix(1);
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (end != token.data() + token.size() || token.empty()) return Number::not_a_number;
  if (ec == std::errc::result_out_of_range) {
    const std::string copy(token);
    value = std::strtod(copy.c_str(), nullptr);
    return std::abs(value) > 1.0 ? Number::beyond_single : Number::ok;  // overflow, or underflow to ~0
  }
  if (ec != std::errc()) return Number::not_a_number;
  if (!std::isfinite(value)) return Number::not_finite;
  return std::abs(value) > static_cast<double>(FLT_MAX) ? Number::beyond_single : Number::ok;
}

/// A vertex coordinate: a finite number that single precision holds (assimp stores floats).
void check_coordinate(string_view token, const std::string& name, std::size_t line) {
  double v = 0.0;
  switch (read_number(token, v)) {
    case Number::ok:
      return;
    case Number::not_a_number:
      fail(name, at_line(line) + "vertex coordinate '" + std::string(token) + "' is not a number; fix that line (e.g. '0.5', '-1.2e-3')");
    case Number::not_finite:
      fail(name, at_line(line) + "has a non-finite coordinate '" + std::string(token) +
                     "' (NaN or infinity); fix or remove that vertex in the source model");
    case Number::beyond_single:
      fail(name, at_line(line) + "coordinate " + std::string(token) +
                     " is beyond single precision (magnitude above 3.4e38), "
                     "the precision mesh files are read in; fix that vertex, or export the model in larger units");
  }
}

/// Any other number on a vertex line (colours, weights, normals).
void check_number(string_view token, const std::string& name, std::size_t line, const char* what) {
  double v = 0.0;
  if (read_number(token, v) == Number::not_a_number)
    fail(name, at_line(line) + std::string(what) + " '" + std::string(token) + "' is not a number; fix that line");
}

/// A whole number (no sign allowed unless `negative_ok`), within int64.
bool read_whole(string_view token, std::int64_t& value) {
  if (token.size() > 1 && token[0] == '+') token.remove_prefix(1);
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && end == token.data() + token.size() && !token.empty();
}

std::int64_t whole_or_fail(string_view token, const std::string& name, std::size_t line, const std::string& what) {
  std::int64_t v = 0;
  if (!read_whole(token, v))
    fail(name, at_line(line) + what + " '" + std::string(token) + "' is not a whole number; the file is corrupt, re-export it");
  return v;
}

void check_index(std::int64_t index, std::int64_t vertices, const std::string& name, std::size_t line, std::int64_t face) {
  if (index < 0 || index >= vertices)
    fail(name, at_line(line) + "face index " + std::to_string(index) + " (face " + std::to_string(face) + ") is outside its " +
                   std::to_string(vertices) + " vertices (0 to " + std::to_string(vertices - 1) + "); the file is corrupt, re-export it");
}

/// The count a header declares does not fit in the bytes after it.
[[noreturn]] void fail_capacity(const std::string& name, const std::string& declared, std::size_t bytes_left, std::int64_t at_most,
                                const std::string& unit) {
  fail(name, "declares " + declared + ", but the " + std::to_string(bytes_left) + " bytes after its header can hold at most " +
                 std::to_string(at_most) + " " + unit + "; the header is wrong or the file is truncated; re-export it");
}

// ---- OFF ----------------------------------------------------------------------------------------

void check_off(const std::string& bytes, const std::string& name) {
  Lines lines(bytes, 0);
  string_view line;
  std::vector<string_view> tok;
  if (!lines.next_content(line, '#')) fail(name, "holds no OFF header (only blanks and comments); it is not a mesh");
  split(line, tok);
  std::size_t first = 0;
  const bool magic = tok[0].size() >= 3 && tok[0].substr(tok[0].size() - 3) == "OFF";
  if (magic) {
    if (tok[0].find('n') != string_view::npos) return;  // nOFF (any dimension): left to assimp, which refuses it
    first = 1;
    if (tok.size() == 1) {
      if (!lines.next_content(line, '#')) fail(name, "ends after its 'OFF' line: the vertex and face counts are missing; re-export it");
      split(line, tok);
      first = 0;
    }
  }
  if (tok.size() < first + 2)
    fail(name, at_line(lines.number()) +
                   "the OFF header needs the vertex and face counts ('OFF' then 'V F E'); the file is not OFF or is corrupt");
  const std::int64_t nv = whole_or_fail(tok[first], name, lines.number(), "the vertex count");
  const std::int64_t nf = whole_or_fail(tok[first + 1], name, lines.number(), "the face count");
  if (nv < 0 || nf < 0) fail(name, at_line(lines.number()) + "the OFF header declares a negative count; the file is corrupt, re-export it");
  // Text: a vertex is at least three one-character numbers with separators ("0 0 0\n"), a face
  // at least a count and an index ("1 0\n"). One byte of slack for a missing final newline.
  const std::size_t left = lines.remaining() + 1;
  const std::string declared = count_of(nv, "vertex", "vertices") + " and " + count_of(nf, "face", "faces");
  if (nv > static_cast<std::int64_t>(left / 6))
    fail_capacity(name, declared, left - 1, static_cast<std::int64_t>(left / 6), "vertices (a vertex takes at least 6 bytes)");
  if (nf > static_cast<std::int64_t>((left - 6 * static_cast<std::size_t>(nv)) / 4))
    fail_capacity(name, declared, left - 1, static_cast<std::int64_t>((left - 6 * static_cast<std::size_t>(nv)) / 4),
                  "faces after " + std::to_string(nv) + " vertices (a face takes at least 4 bytes)");
  for (std::int64_t v = 0; v < nv; ++v) {
    if (!lines.next_content(line, '#'))
      fail(name, "declares " + std::to_string(nv) + " vertices but holds only " + std::to_string(v) +
                     " vertex lines: the file is truncated; re-export it");
    split(line, tok);
    if (tok.size() < 3)
      fail(name, at_line(lines.number()) + "a vertex needs three coordinates, found " + std::to_string(tok.size()) + "; fix that line");
    for (std::size_t k = 0; k < tok.size(); ++k) {
      if (k < 3)
        check_coordinate(tok[k], name, lines.number());
      else
        check_number(tok[k], name, lines.number(), "vertex value");
    }
  }
  for (std::int64_t f = 0; f < nf; ++f) {
    if (!lines.next_content(line, '#'))
      fail(name, "declares " + std::to_string(nf) + " faces but holds only " + std::to_string(f) +
                     " face lines: the file is truncated; re-export it");
    split(line, tok);
    const std::int64_t n = whole_or_fail(tok[0], name, lines.number(), "the face's vertex count");
    if (n < 1 || static_cast<std::size_t>(n) >= tok.size())
      fail(name, at_line(lines.number()) + "the face declares " + std::to_string(n) + " vertices but lists " +
                     std::to_string(tok.size() - 1) + "; the file is corrupt, re-export it");
    for (std::int64_t k = 1; k <= n; ++k)
      check_index(whole_or_fail(tok[static_cast<std::size_t>(k)], name, lines.number(), "face index"), nv, name, lines.number(), f);
  }
}

// ---- PLY ----------------------------------------------------------------------------------------

struct PlyProperty {
  std::string name;
  int size = 0;        // bytes of the scalar (or of each list item)
  int count_size = 0;  // > 0 for a list: bytes of its count
  char kind = 'f';     // 'f' float, 'i' signed, 'u' unsigned (of the scalar or the list items)
  char count_kind = 'u';
};

struct PlyElement {
  std::string name;
  std::int64_t count = 0;
  std::vector<PlyProperty> properties;
};

/// Byte size and kind of a PLY scalar type name; size 0 when unknown.
std::pair<int, char> ply_type(string_view t) {
  if (t == "char" || t == "int8") return {1, 'i'};
  if (t == "uchar" || t == "uint8") return {1, 'u'};
  if (t == "short" || t == "int16") return {2, 'i'};
  if (t == "ushort" || t == "uint16") return {2, 'u'};
  if (t == "int" || t == "int32") return {4, 'i'};
  if (t == "uint" || t == "uint32") return {4, 'u'};
  if (t == "float" || t == "float32") return {4, 'f'};
  if (t == "double" || t == "float64") return {8, 'f'};
  return {0, 'f'};
}

struct PlyHeader {
  enum class Format { ascii, little, big } format = Format::ascii;
  std::vector<PlyElement> elements;
  std::size_t body = 0;  // offset of the first byte after end_header
  std::size_t body_line = 0;
};

PlyHeader read_ply_header(const std::string& bytes, const std::string& name) {
  const std::size_t end = bytes.find("end_header");
  if (end == std::string::npos) fail(name, "has no 'end_header' line: it is not a PLY file, or its header is cut off; re-export it");
  reject_binary_bytes(bytes, 0, end, name, "PLY headers");
  PlyHeader h;
  Lines lines(bytes, 0);
  string_view line;
  std::vector<string_view> tok;
  lines.next(line);
  if (line.substr(0, 3) != "ply") fail(name, "does not start with 'ply': it is not a PLY file");
  bool format_seen = false;
  while (lines.next(line)) {
    split(line, tok);
    if (tok.empty() || tok[0] == "comment" || tok[0] == "obj_info") continue;
    const std::size_t n = lines.number();
    if (tok[0] == "end_header") {
      h.body = lines.offset();
      h.body_line = n;
      break;
    }
    if (tok[0] == "format" && tok.size() >= 2) {
      format_seen = true;
      if (tok[1] == "ascii")
        h.format = PlyHeader::Format::ascii;
      else if (tok[1] == "binary_little_endian")
        h.format = PlyHeader::Format::little;
      else if (tok[1] == "binary_big_endian")
        h.format = PlyHeader::Format::big;
      else
        fail(name, at_line(n) + "unknown PLY format '" + std::string(tok[1]) + "' (ascii, binary_little_endian or binary_big_endian)");
    } else if (tok[0] == "element" && tok.size() >= 3) {
      const std::int64_t count = whole_or_fail(tok[2], name, n, "the element count");
      if (count < 0) fail(name, at_line(n) + "element '" + std::string(tok[1]) + "' declares a negative count; the file is corrupt");
      h.elements.push_back({std::string(tok[1]), count, {}});
    } else if (tok[0] == "property" && !h.elements.empty()) {
      PlyProperty p;
      const bool list = tok.size() >= 5 && tok[1] == "list";
      if (!list && tok.size() < 3) fail(name, at_line(n) + "a property needs a type and a name; the header is corrupt");
      const auto [size, kind] = ply_type(tok[list ? 3 : 1]);
      if (size == 0) fail(name, at_line(n) + "unknown PLY property type '" + std::string(tok[list ? 3 : 1]) + "'; the header is corrupt");
      p.size = size;
      p.kind = kind;
      if (list) {
        const auto [csize, ckind] = ply_type(tok[2]);
        if (csize == 0 || ckind == 'f')
          fail(name, at_line(n) + "a list count must have an integer type, got '" + std::string(tok[2]) + "'");
        p.count_size = csize;
        p.count_kind = ckind;
      }
      p.name = std::string(tok.back());
      h.elements.back().properties.push_back(p);
    }
  }
  if (!format_seen) fail(name, "has no 'format' line in its PLY header; the header is corrupt, re-export it");
  for (std::size_t a = 0; a < h.elements.size(); ++a) {
    const PlyElement& e = h.elements[a];
    if (e.count > 0 && e.properties.empty())
      fail(name,
           "declares " + std::to_string(e.count) + " '" + e.name + "' elements with no properties; the header is corrupt, re-export it");
    for (std::size_t b = 0; b < a; ++b)
      if (h.elements[b].name == e.name)
        fail(name, "declares the element '" + e.name + "' twice in its PLY header; the header is corrupt, re-export it");
  }
  if (h.body == 0) fail(name, "has no 'end_header' line: its header is cut off; re-export it");
  return h;
}

/// The least bytes one element can take: text needs a character and a separator per value (a
/// list at least its count), binary the sizes of its scalars and list counts.
std::size_t least_bytes(const PlyElement& e, bool ascii) {
  std::size_t b = 0;
  for (const PlyProperty& p : e.properties) b += ascii ? 2 : static_cast<std::size_t>(p.count_size > 0 ? p.count_size : p.size);
  return b;
}

void check_ply_capacity(const PlyHeader& h, std::size_t left, const std::string& name) {
  const bool ascii = h.format == PlyHeader::Format::ascii;
  std::string declared;
  for (const PlyElement& e : h.elements)
    declared += (declared.empty() ? "" : " and ") + count_of(e.count, e.name + " element", e.name + " elements");
  std::size_t room = left + (ascii ? 1 : 0);
  for (const PlyElement& e : h.elements) {
    const std::size_t each = least_bytes(e, ascii);
    if (each == 0) continue;
    const std::size_t fits = room / each;
    if (static_cast<std::uint64_t>(e.count) > fits)
      fail_capacity(name, declared, left, static_cast<std::int64_t>(fits),
                    e.name + (fits == 1 ? " element" : " elements") +
                        (&e == &h.elements.front() ? std::string() : " after the elements before them") + " (each takes at least " +
                        std::to_string(each) + " bytes)");
    room -= static_cast<std::size_t>(e.count) * each;
  }
}

bool is_coordinate(const PlyElement& e, const PlyProperty& p) {
  return e.name == "vertex" && (p.name == "x" || p.name == "y" || p.name == "z");
}

std::int64_t vertex_count(const PlyHeader& h) {
  for (const PlyElement& e : h.elements)
    if (e.name == "vertex") return e.count;
  return 0;
}

bool is_face_index(const PlyElement& e, const PlyProperty& p) {
  return (e.name == "face" || e.name == "edge") && p.count_size > 0 && (p.name == "vertex_indices" || p.name == "vertex_index");
}

void check_ply_ascii(const std::string& bytes, const PlyHeader& h, const std::string& name) {
  reject_binary_bytes(bytes, h.body, bytes.size(), name, "ASCII PLY");
  Lines lines(bytes, h.body);  // its numbers count from the header's last line
  string_view line;
  std::vector<string_view> tok;
  const std::int64_t nv = vertex_count(h);
  for (const PlyElement& e : h.elements) {
    for (std::int64_t i = 0; i < e.count; ++i) {
      if (!lines.next_content(line, '\0'))
        fail(name, "declares " + std::to_string(e.count) + " " + e.name + " elements but holds only " + std::to_string(i) +
                       ": the file is truncated; re-export it");
      const std::size_t at = h.body_line + lines.number();
      split(line, tok);
      std::size_t k = 0;
      for (const PlyProperty& p : e.properties) {
        if (k >= tok.size())
          fail(name, at_line(at) + e.name + " " + std::to_string(i) + " has too few values for its properties; the file is corrupt");
        if (p.count_size == 0) {
          if (is_coordinate(e, p))
            check_coordinate(tok[k], name, at);
          else
            check_number(tok[k], name, at, (p.name + " value").c_str());
          ++k;
          continue;
        }
        const std::int64_t n = whole_or_fail(tok[k++], name, at, "the list count");
        if (n == 0 && is_face_index(e, p))
          fail(name, at_line(at) + "face " + std::to_string(i) + " lists no vertices; the file is corrupt, re-export it");
        if (n < 0 || static_cast<std::size_t>(n) > tok.size() - k)
          fail(name, at_line(at) + "a list declares " + std::to_string(n) + " items but the line holds " + std::to_string(tok.size() - k) +
                         "; the file is corrupt");
        for (std::int64_t j = 0; j < n; ++j, ++k) {
          if (is_face_index(e, p))
            check_index(whole_or_fail(tok[k], name, at, "face index"), nv, name, at, i);
          else
            check_number(tok[k], name, at, (p.name + " item").c_str());
        }
      }
    }
  }
}

/// One binary scalar as a double, in the file's byte order.
double read_scalar(const char* at, int size, char kind, bool big) {
  unsigned char b[8];
  std::memcpy(b, at, static_cast<std::size_t>(size));
  if (big) std::reverse(b, b + size);
  switch (size) {
    case 1:
      return kind == 'i' ? static_cast<double>(static_cast<std::int8_t>(b[0])) : static_cast<double>(b[0]);
    case 2: {
      std::int16_t i;
      std::uint16_t u;
      std::memcpy(&i, b, 2);
      std::memcpy(&u, b, 2);
      return kind == 'i' ? i : u;
    }
    case 4: {
      if (kind == 'f') {
        float f;
        std::memcpy(&f, b, 4);
        return f;
      }
      std::int32_t i;
      std::uint32_t u;
      std::memcpy(&i, b, 4);
      std::memcpy(&u, b, 4);
      return kind == 'i' ? static_cast<double>(i) : static_cast<double>(u);
    }
    default: {
      double d;
      std::memcpy(&d, b, 8);
      return d;
    }
  }
}

void check_ply_binary(const std::string& bytes, const PlyHeader& h, const std::string& name) {
  const bool big = h.format == PlyHeader::Format::big;
  const std::int64_t nv = vertex_count(h);
  std::size_t pos = h.body;
  auto need = [&](std::size_t n, const PlyElement& e, std::int64_t i) {
    if (pos + n > bytes.size())
      fail(name, "ends inside " + e.name + " " + std::to_string(i) + " of " + std::to_string(e.count) + " (byte " +
                     std::to_string(bytes.size()) + "): the file is truncated; re-export it");
  };
  for (const PlyElement& e : h.elements) {
    for (std::int64_t i = 0; i < e.count; ++i) {
      for (const PlyProperty& p : e.properties) {
        if (p.count_size == 0) {
          need(static_cast<std::size_t>(p.size), e, i);
          const double v = read_scalar(bytes.data() + pos, p.size, p.kind, big);
          if (is_coordinate(e, p) && !std::isfinite(v))
            fail(name, "has a non-finite coordinate (NaN or infinity) at vertex " + std::to_string(i) +
                           "; fix or remove that vertex in the source model");
          if (is_coordinate(e, p) && std::abs(v) > static_cast<double>(FLT_MAX))
            fail(name, "vertex " + std::to_string(i) +
                           " has a coordinate beyond single precision (magnitude above 3.4e38), the precision mesh "
                           "files are read in; fix that vertex, or export the model in larger units");
          pos += static_cast<std::size_t>(p.size);
          continue;
        }
        need(static_cast<std::size_t>(p.count_size), e, i);
        const double n = read_scalar(bytes.data() + pos, p.count_size, p.count_kind, big);
        pos += static_cast<std::size_t>(p.count_size);
        if (n < 0) fail(name, e.name + " " + std::to_string(i) + " declares a negative list length; the file is corrupt, re-export it");
        if (n == 0 && is_face_index(e, p))
          fail(name, "face " + std::to_string(i) + " lists no vertices; the file is corrupt, re-export it");
        const auto items = static_cast<std::size_t>(n);
        need(items * static_cast<std::size_t>(p.size), e, i);
        if (is_face_index(e, p))
          for (std::size_t j = 0; j < items; ++j)
            if (const double idx = read_scalar(bytes.data() + pos + j * static_cast<std::size_t>(p.size), p.size, p.kind, big);
                idx < 0 || idx >= static_cast<double>(nv))
              fail(name, "has a face index " + std::to_string(static_cast<std::int64_t>(idx)) + " (face " + std::to_string(i) +
                             ") outside its " + std::to_string(nv) + " vertices; the file is corrupt, re-export it");
        pos += items * static_cast<std::size_t>(p.size);
      }
    }
  }
}

void check_ply(const std::string& bytes, const std::string& name) {
  const PlyHeader h = read_ply_header(bytes, name);
  check_ply_capacity(h, bytes.size() - h.body, name);
  if (h.format == PlyHeader::Format::ascii)
    check_ply_ascii(bytes, h, name);
  else
    check_ply_binary(bytes, h, name);
}

// ---- OBJ ----------------------------------------------------------------------------------------

[[noreturn]] void fail_obj_index(const std::string& name, std::size_t line, std::int64_t index, std::int64_t vertices, const char* where) {
  fail(name, at_line(line) + "face refers to vertex " + std::to_string(index) + ", but the file defines " + std::to_string(vertices) +
                 " vertices" + where + "; the file is corrupt, re-export it");
}

/// A face/line/point corner "v", "v/t", "v//n" or "v/t/n" and its vertex index (OBJ indices are
/// 1-based; negative ones count back from the last vertex defined so far). Positive indices may
/// refer forward: the largest is checked against the total at the end.
void check_obj_corner(string_view corner, std::int64_t defined, const std::string& name, std::size_t line, std::int64_t& largest,
                      std::size_t& largest_line) {
  const string_view v = corner.substr(0, corner.find('/'));
  std::int64_t index = 0;
  if (!read_whole(v, index))
    fail(name, at_line(line) + "face vertex '" + std::string(corner) +
                   "' is not a whole number (a face is 'f 1 2 3', or 'f 1/1/1 ...'); fix that line");
  if (index == 0 || (index < 0 && defined + index < 0)) fail_obj_index(name, line, index, defined, " before it");
  if (index > largest) {
    largest = index;
    largest_line = line;
  }
}

void check_obj(const std::string& bytes, const std::string& name) {
  Lines lines(bytes, 0);
  string_view line;
  std::vector<string_view> tok;
  std::int64_t vertices = 0, largest = 0;
  std::size_t largest_line = 0;
  while (lines.next_content(line, '#')) {
    split(line, tok);
    const string_view key = tok[0];
    const std::size_t n = lines.number();
    if (key == "v") {
      if (tok.size() < 4)
        fail(name,
             at_line(n) + "a vertex needs three coordinates ('v x y z'), found " + std::to_string(tok.size() - 1) + "; fix that line");
      for (std::size_t k = 1; k < tok.size(); ++k) {
        if (k <= 3)
          check_coordinate(tok[k], name, n);
        else
          check_number(tok[k], name, n, "vertex value");
      }
      ++vertices;
    } else if (key == "vn" || key == "vt") {
      for (std::size_t k = 1; k < tok.size(); ++k) check_number(tok[k], name, n, key == "vn" ? "normal component" : "texture coordinate");
    } else if (key == "f" || key == "l" || key == "p") {
      for (std::size_t k = 1; k < tok.size(); ++k) check_obj_corner(tok[k], vertices, name, n, largest, largest_line);
    }
  }
  if (largest > vertices) fail_obj_index(name, largest_line, largest, vertices, "");
}

// ---- STL ----------------------------------------------------------------------------------------

/// Whether bytes[at ..] starts with `word` in any case (ASCII STL keywords: other readers accept
/// "SOLID", "Facet Normal" and "VERTEX", as some CAD exporters write them).
bool has_word_at(const std::string& bytes, std::size_t at, std::string_view word) {
  if (at + word.size() > bytes.size()) return false;
  for (std::size_t k = 0; k < word.size(); ++k)
    if (std::tolower(static_cast<unsigned char>(bytes[at + k])) != word[k]) return false;
  return true;
}

bool starts_with_solid(const std::string& bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  return has_word_at(bytes, i, "solid");
}

/// Whether the first 64 KiB hold a "facet" keyword, in any case.
bool has_facet_keyword(const std::string& bytes) {
  const std::size_t end = std::min<std::size_t>(bytes.size(), 65536);
  for (std::size_t i = 0; i < end; ++i)
    if ((bytes[i] == 'f' || bytes[i] == 'F') && has_word_at(bytes, i, "facet")) return true;
  return false;
}

/// The keywords of an ASCII STL in lower case, in place (assimp reads only lower case). A line's
/// first word is lowered when it is a keyword, and the second of "facet normal" and "outer loop";
/// names after "solid" and "endsolid" keep their case (they name regions).
void lower_stl_keywords(std::string& bytes) {
  static constexpr std::array<std::string_view, 7> kFirst{"solid", "facet", "outer", "vertex", "endloop", "endfacet", "endsolid"};
  auto lower_word = [&](std::size_t at, std::size_t length) {
    for (std::size_t k = at; k < at + length; ++k) bytes[k] = static_cast<char>(std::tolower(static_cast<unsigned char>(bytes[k])));
  };
  auto word_end = [&](std::size_t i) {
    while (i < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
    return i;
  };
  auto skip_blanks = [&](std::size_t i) {
    while (i < bytes.size() && (bytes[i] == ' ' || bytes[i] == '\t')) ++i;
    return i;
  };
  std::size_t i = 0;
  while (i < bytes.size()) {
    while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
    const std::size_t end = word_end(i);
    for (std::string_view word : kFirst) {
      if (end - i != word.size() || !has_word_at(bytes, i, word)) continue;
      lower_word(i, word.size());
      if (word == "facet" || word == "outer") {
        const std::size_t next = skip_blanks(end), next_end = word_end(next);
        const std::string_view second = word == "facet" ? "normal" : "loop";
        if (next_end - next == second.size() && has_word_at(bytes, next, second)) lower_word(next, second.size());
      }
      break;
    }
    i = bytes.find('\n', end);
    if (i == std::string::npos) break;
  }
}

bool has_binary_stl_size(const std::string& bytes) {
  if (bytes.size() < 84) return false;
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, sizeof(count));
  return 84ull + 50ull * count == bytes.size();
}

/// Whether the file is binary STL: exactly 84 + 50 n bytes, whatever its header says (a binary
/// header may start with "solid"). Refuses the broken binaries assimp would read as ASCII.
bool is_binary_stl(const std::string& bytes, const std::string& name) {
  if (bytes.size() < 84) {
    if (starts_with_solid(bytes)) return false;
    fail(name, "is too short (" + std::to_string(bytes.size()) + " bytes) to be a binary STL and is not ASCII STL; it is not a mesh");
  }
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, sizeof(count));
  const std::uint64_t expected = 84ull + 50ull * count;
  if (expected == bytes.size()) return true;
  const bool looks_ascii =
      starts_with_solid(bytes) && has_facet_keyword(bytes) &&
      std::none_of(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(bytes.size(), 4096)),
                   [](char c) { return c == '\0'; });
  if (looks_ascii) return false;
  const bool text =
      std::all_of(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(bytes.size(), 4096)), [](char c) {
        const auto u = static_cast<unsigned char>(c);
        return u >= 0x20 || u == '\n' || u == '\r' || u == '\t';
      });
  if (text && !starts_with_solid(bytes))
    fail(name,
         "is text but not ASCII STL (which starts with 'solid' and lists 'facet' blocks), and its size is not that of a binary STL; "
         "it is not a mesh, or not an STL: check the file");
  if (count == 0) fail(name, "is a binary STL that declares 0 triangles: the file holds no mesh; re-export it");
  fail(name, "is a binary STL that is truncated or corrupt: its header declares " + std::to_string(count) + " triangles (" +
                 std::to_string(expected) + " bytes) but the file holds " + std::to_string(bytes.size()) + " bytes, so at most " +
                 count_of(static_cast<std::int64_t>((bytes.size() - 84) / 50), "triangle", "triangles") +
                 "; re-export or re-download the file");
}

void check_ascii_stl(const std::string& bytes, const std::string& name) {
  Lines lines(bytes, 0);
  string_view line;
  std::vector<string_view> tok;
  while (lines.next_content(line, '\0')) {
    split(line, tok);
    if (tok[0] != "vertex") continue;
    if (tok.size() != 4)
      fail(name,
           at_line(lines.number()) + "a vertex line needs three coordinates ('vertex x y z'), found " + std::to_string(tok.size() - 1));
    for (std::size_t k = 1; k < 4; ++k) check_coordinate(tok[k], name, lines.number());
  }
}

}  // namespace

std::string checked_mesh_bytes(std::string bytes, const std::string& format, const std::string& name) {
  if (format == "stl" && has_binary_stl_size(bytes)) return bytes;
  reject_wide_text(bytes, name);
  const std::size_t bom = strip_utf8_bom(bytes);
  if (bytes.find_first_not_of(" \t\r\n\f\v") == std::string::npos)
    fail(name, "holds only blank space (" + std::to_string(bytes.size() + bom) + " bytes); it is not a mesh, re-export it");
  if (format == "obj" || format == "off") reject_binary_bytes(bytes, 0, bytes.size(), name, format == "obj" ? "OBJ" : "OFF", bom);
  if (format == "stl") {
    if (!is_binary_stl(bytes, name)) {
      reject_binary_bytes(bytes, 0, bytes.size(), name, "ASCII STL", bom);
      lower_stl_keywords(bytes);
      check_ascii_stl(bytes, name);
    }
  } else if (format == "off") {
    check_off(bytes, name);
  } else if (format == "ply") {
    check_ply(bytes, name);
  } else if (format == "obj") {
    check_obj(bytes, name);
  }
  return bytes;
}

}  // namespace nlgeo
