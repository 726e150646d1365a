// Scene files: toml++ parses, `--set` overrides edit the tree, then every table is read through a
// `Section` that knows its keys, so each message can say FILE:LINE: KEY: problem; fix.
#include "apps/common/scene.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include <nlgeo/geometry/input_file.hpp>

#include "apps/common/expression.hpp"

namespace nlgeo::app {

std::string to_string(TimeMode mode) { return mode == TimeMode::steady ? "steady" : "transient"; }

const std::vector<std::string>& scene_field_names() {
  static const std::vector<std::string> names{"sdf", "normal", "closest", "region", "layer", "phase", "kappa", "solution", "error"};
  return names;
}

const std::vector<std::string>& volume_variables() {
  static const std::vector<std::string> names{"x", "y", "z", "t"};
  return names;
}

const std::vector<std::string>& boundary_variables() {
  static const std::vector<std::string> names{"x", "y", "z", "nx", "ny", "nz", "t", "u"};
  return names;
}

const std::vector<std::string>& surface_variables() {
  static const std::vector<std::string> names{"x", "y", "z", "nx", "ny", "nz", "t"};
  return names;
}

const std::vector<std::string>& region_variables() {
  static const std::vector<std::string> names{"x", "y", "z", "nx", "ny", "nz"};
  return names;
}

namespace {

using Names = std::vector<std::string>;

const Names kTables{"geometry", "discretization", "problem", "time", "output"};
/// Names nonlocal/kernels.cpp `parse_kernel_kind` accepts.
template <class E>
Names names_of(const std::vector<E>& values) {
  Names names;
  for (E v : values) names.push_back(to_string(v));
  return names;
}

const Names kKernels{"quintic", "constant", "linear", "gaussian", "sign-changing"};
const Names kGeometryFields{"sdf", "normal", "closest", "region", "layer", "phase"};

std::string joined(const Names& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

bool contains(const Names& names, const std::string& name) { return std::find(names.begin(), names.end(), name) != names.end(); }

std::string in_quotes(std::string_view s) { return "\"" + std::string(s) + "\""; }

std::string trimmed(std::string_view s) {
  const auto space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return std::string(s);
}

/// Shortest text that reads back as the same double ("0.1", "1e-10", "-1.5").
std::string number_text(double v) {
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
  return std::string(buffer.data(), result.ptr);
}

/// Case-insensitive edit distance counting an adjacent transposition as one edit ("detla" ->
/// "delta" is 1), so that typical typos rank first.
std::size_t edit_distance(std::string_view a, std::string_view b) {
  const auto low = [](char c) { return std::tolower(static_cast<unsigned char>(c)); };
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1, 0));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = low(a[i - 1]) == low(b[j - 1]) ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && low(a[i - 1]) == low(b[j - 2]) && low(a[i - 2]) == low(b[j - 1]))
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  }
  return d[a.size()][b.size()];
}

/// "did you mean 'delta'?" when `name` is a plausible typo of an option (at most 2 edits and at
/// most half the longer word, so "x" does not suggest "h"), else `otherwise`.
std::string suggestion(const std::string& name, const Names& options, const std::string& otherwise) {
  std::size_t best = std::numeric_limits<std::size_t>::max();
  std::string pick;
  for (const std::string& option : options) {
    const std::size_t d = edit_distance(name, option);
    if (d < best && d <= 2 && 2 * d <= std::max(name.size(), option.size())) {
      best = d;
      pick = option;
    }
  }
  return pick.empty() ? otherwise : "did you mean '" + pick + "'?";
}

/// A node as messages show it: `string "0.01"`, `integer 3`, `boolean true`, `an array`.
std::string describe(const toml::node& n) {
  if (const auto* s = n.as_string()) return "string " + in_quotes(s->get());
  if (const auto* i = n.as_integer()) return "integer " + std::to_string(i->get());
  if (const auto* f = n.as_floating_point()) return "float " + number_text(f->get());
  if (const auto* b = n.as_boolean()) return std::string("boolean ") + (b->get() ? "true" : "false");
  if (n.is_array()) return "an array";
  if (n.is_table()) return "a table";
  return "a date/time";
}

/// The value of `v = TEXT` when TEXT is exactly one TOML value, else nothing.
std::optional<toml::table> parse_value(const std::string& text) {
  try {
    toml::table parsed = toml::parse("v = " + text, std::string_view("--set"));
    if (parsed.size() == 1 && parsed.get("v") != nullptr) return parsed;
  } catch (const toml::parse_error&) {
  }
  return std::nullopt;
}

/// "k h" / "kh" / "h": the factor k > 0, or nothing when the text is not of that form.
std::optional<double> h_multiple(std::string_view text) {
  std::string s = trimmed(text);
  if (s.empty() || s.back() != 'h') return std::nullopt;
  s = trimmed(std::string_view(s).substr(0, s.size() - 1));
  if (s.empty()) return 1.0;
  double k = 0.0;
  const auto result = std::from_chars(s.data(), s.data() + s.size(), k);
  if (result.ec != std::errc{} || result.ptr != s.data() + s.size() || !std::isfinite(k) || !(k > 0.0)) return std::nullopt;
  return k;
}

/// What every reader needs to place a message: the file name, the base directory for mesh paths
/// and the dotted keys that `--set` wrote (a key under one of them reads "--set" as location).
struct Context {
  std::string file;
  std::filesystem::path base;
  std::set<std::string> overridden;

  bool is_overridden(const std::string& path) const {
    for (const std::string& p : overridden) {
      if (path == p) return true;
      if (path.size() > p.size() && path.compare(0, p.size(), p) == 0 && (path[p.size()] == '.' || path[p.size()] == '[')) return true;
    }
    return false;
  }
  /// "--set", "FILE:LINE" or "FILE" (a node without a line, e.g. an absent table).
  std::string where(const std::string& path, const toml::node* node) const {
    if (is_overridden(path)) return "--set";
    if (node != nullptr && node->source().begin.line > 0) return file + ":" + std::to_string(node->source().begin.line);
    return file;
  }
  [[noreturn]] static void fail(const std::string& where, const std::string& key, const std::string& message) {
    throw SceneError(where + ": " + key + ": " + message);
  }
};

enum class Bound { any, positive, non_negative };

/// One TOML table (possibly absent) with its dotted path, header text and accepted keys: typed
/// getters that default when a key is absent and raise SceneError naming key and line otherwise.
class Section {
 public:
  Section(const Context& ctx, const toml::table* table, std::string path, std::string header, const Names& keys)
      : ctx_(ctx), table_(table), path_(std::move(path)), header_(std::move(header)), keys_(keys) {}

  const toml::node* find(const std::string& k) const { return table_ != nullptr ? table_->get(k) : nullptr; }
  std::string key(const std::string& k) const { return path_ + "." + k; }
  std::string location() const { return ctx_.where(path_, table_); }
  std::string where(const std::string& k) const {
    const toml::node* n = find(k);
    return n != nullptr ? ctx_.where(key(k), n) : location();
  }
  const std::string& header() const { return header_; }

  [[noreturn]] void fail(const std::string& k, const std::string& message) const { Context::fail(where(k), key(k), message); }
  [[noreturn]] void missing(const std::string& k, const std::string& example) const {
    Context::fail(location(), key(k), "required key missing; add e.g. " + example + " under " + header_);
  }
  /// "expected X, got Y", plus "write it without quotes" when a quoted string holds a TOML value.
  [[noreturn]] void wrong_type(const std::string& k, const toml::node& n, const std::string& expected) const {
    std::string message = "expected " + expected + ", got " + describe(n);
    if (const auto* s = n.as_string()) {
      const auto parsed = parse_value(s->get());
      if (parsed && !parsed->get("v")->is_string()) message += "; write it without quotes: " + k + " = " + s->get();
    }
    fail(k, message);
  }

  /// The first unknown key (by line) is an error that suggests the closest known key.
  void check_keys() const {
    if (table_ == nullptr) return;
    std::optional<std::pair<std::uint32_t, std::string>> first;
    for (auto&& [k, node] : *table_) {
      if (contains(keys_, std::string(k.str()))) continue;
      const std::uint32_t line = node.source().begin.line;
      if (!first || line < first->first) first = std::make_pair(line, std::string(k.str()));
    }
    if (!first) return;
    const toml::node* n = find(first->second);
    const std::string what = n->is_table() || n->is_array_of_tables() ? "unknown table" : "unknown key";
    fail(first->second, what + "; " + suggestion(first->second, keys_, "remove it or fix the spelling") + " (keys of " + header_ + ": " +
                            joined(keys_) + ")");
  }

  std::optional<double> number(const std::string& k, Bound bound = Bound::any) const {
    const toml::node* n = find(k);
    if (n == nullptr) return std::nullopt;
    double v = 0.0;
    if (const auto* i = n->as_integer())
      v = static_cast<double>(i->get());
    else if (const auto* f = n->as_floating_point())
      v = f->get();
    else
      wrong_type(k, *n, "a number");
    if (!std::isfinite(v)) fail(k, "must be finite, got " + describe(*n) + "; give a finite number");
    check(k, v, bound);
    return v;
  }
  double number(const std::string& k, double fallback, Bound bound) const { return number(k, bound).value_or(fallback); }
  double required(const std::string& k, const std::string& example, Bound bound) const {
    if (find(k) == nullptr) missing(k, example);
    return *number(k, bound);
  }
  void check(const std::string& k, double v, Bound bound) const {
    if (bound == Bound::positive && !(v > 0.0)) fail(k, "must be > 0, got " + number_text(v) + "; give a positive value");
    if (bound == Bound::non_negative && !(v >= 0.0)) fail(k, "must be >= 0, got " + number_text(v) + "; give zero or a positive value");
  }

  int integer(const std::string& k, int fallback, int minimum) const {
    const toml::node* n = find(k);
    if (n == nullptr) return fallback;
    const auto* i = n->as_integer();
    if (i == nullptr) wrong_type(k, *n, "an integer");
    const std::int64_t v = i->get();
    if (v < minimum) fail(k, "must be >= " + std::to_string(minimum) + ", got " + std::to_string(v));
    if (v > std::numeric_limits<int>::max())
      fail(k, "is too large, got " + std::to_string(v) + "; at most " + std::to_string(std::numeric_limits<int>::max()));
    return static_cast<int>(v);
  }

  bool boolean(const std::string& k, bool fallback) const {
    const toml::node* n = find(k);
    if (n == nullptr) return fallback;
    const auto* b = n->as_boolean();
    if (b == nullptr) wrong_type(k, *n, "a boolean (true or false)");
    return b->get();
  }

  std::optional<std::string> string(const std::string& k) const {
    const toml::node* n = find(k);
    if (n == nullptr) return std::nullopt;
    const auto* s = n->as_string();
    if (s == nullptr) wrong_type(k, *n, "a string");
    return s->get();
  }
  std::string required_string(const std::string& k, const std::string& example) const {
    if (find(k) == nullptr) missing(k, example);
    std::string s = *string(k);
    if (trimmed(s).empty()) fail(k, "must not be empty; write e.g. " + example);
    return s;
  }

  /// A string that must be one of `options` ("an unknown kernel; did you mean ...").
  std::string choice(const std::string& k, const std::string& fallback, const Names& options, const std::string& what) const {
    const toml::node* n = find(k);
    if (n == nullptr) return fallback;
    if (!n->is_string()) wrong_type(k, *n, "a string (one of: " + joined(options) + ")");
    const std::string s = *string(k);
    if (!contains(options, s))
      fail(k, in_quotes(s) + " is not a known " + what + "; " + suggestion(s, options, "use one of them") + " (" + what +
                  "s: " + joined(options) + ")");
    return s;
  }

  /// One of `values`, named by their to_string: choice() over those names.
  template <class E>
  E choose(const std::string& k, E fallback, const std::vector<E>& values, const std::string& what) const {
    const std::string name = choice(k, to_string(fallback), names_of(values), what);
    for (E v : values)
      if (to_string(v) == name) return v;
    return fallback;
  }

  /// An array of `min_size` to `max_size` finite numbers; missing components are 0.
  Vec3 vector(const std::string& k, const Vec3& fallback, std::size_t min_size, std::size_t max_size) const {
    const toml::node* n = find(k);
    if (n == nullptr) return fallback;
    const std::string count =
        min_size == max_size ? std::to_string(min_size) : std::to_string(min_size) + " to " + std::to_string(max_size);
    const std::string expected = "an array of " + count + (max_size == 1 ? " number" : " numbers");
    const auto* a = n->as_array();
    if (a == nullptr) wrong_type(k, *n, expected);
    if (a->size() < min_size || a->size() > max_size)
      fail(k, "expected " + expected + ", got " + std::to_string(a->size()) + (a->size() == 1 ? " value" : " values"));
    Vec3 v{0.0, 0.0, 0.0};
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      const std::string element = key(k) + "[" + std::to_string(i) + "]";
      if (const auto* integer = e.as_integer())
        v[i] = static_cast<double>(integer->get());
      else if (const auto* f = e.as_floating_point())
        v[i] = f->get();
      else
        Context::fail(ctx_.where(key(k), &e), element, "expected a number, got " + describe(e));
      if (!std::isfinite(v[i])) Context::fail(ctx_.where(key(k), &e), element, "must be finite; give a finite number");
    }
    return v;
  }

  /// An expression (string, or a number turned into text) compiled over `variables` to check it.
  /// Absent: empty text (not given) with key and the table's location; defaults are the reader's.
  SceneExpression expression(const std::string& k, const Names& variables) const {
    SceneExpression e;
    e.key = key(k);
    const toml::node* n = find(k);
    if (n == nullptr) {
      e.where = location();
      return e;
    }
    e.where = where(k);
    if (const auto* s = n->as_string())
      e.text = s->get();
    else if (const auto* i = n->as_integer())
      e.text = std::to_string(i->get());
    else if (n->is_floating_point())
      e.text = number_text(*number(k));
    else
      wrong_type(k, *n, "an expression (a string such as \"sin(x)\") or a number");
    if (trimmed(e.text).empty()) fail(k, "the expression is empty; write one, e.g. " + k + " = \"0\", or remove the key");
    try {
      const Expression compiled(e.text, variables);
    } catch (const ParameterError& err) {
      fail(k, std::string("the expression does not parse: ") + err.what());
    }
    return e;
  }

  /// The node of an array-of-tables key ([[problem.boundary]]) as tables; empty when absent.
  std::vector<const toml::table*> tables(const std::string& k) const {
    std::vector<const toml::table*> out;
    const toml::node* n = find(k);
    if (n == nullptr) return out;
    const auto* a = n->as_array();
    if (a == nullptr) wrong_type(k, *n, "[[" + key(k) + "]] tables (an array of tables)");
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      if (!e.is_table())
        Context::fail(ctx_.where(key(k), &e), key(k) + "[" + std::to_string(i) + "]",
                      "expected a table, got " + describe(e) + "; write each entry as a [[" + key(k) + "]] table");
      out.push_back(e.as_table());
    }
    return out;
  }

 private:
  const Context& ctx_;
  const toml::table* table_;
  std::string path_;
  std::string header_;
  const Names& keys_;
};

bool reads(const SceneExpression& e, const Names& variables, const std::string& variable) {
  return e.given() && Expression(e.text, variables).uses(variable);
}

const toml::table* table_of(const toml::table& root, const std::string& name) {
  const toml::node* n = root.get(name);
  return n != nullptr ? n->as_table() : nullptr;
}

// --- The keys: one table per section, the single place each key is spelled. -------------------
// A Field is a key's name, its default as the reference shows it and its meaning; plain keys also
// carry how they are read into their struct and rendered into resolved_json. Keys without a
// `read` (lengths, expressions, the mesh and shape, boundary data) are read by the section's own
// reader by name and rendered by render(); their rows still document them and make them known.

template <class T>
struct Field {
  std::string key, fallback, meaning;
  std::function<void(const Section&, T&)> read;
  std::function<nlohmann::json(const T&)> render;
  /// [geometry] only: "mesh" or "shape" for keys that belong to one kind of geometry.
  std::string only_for;
};

/// Where a key's value lives in the struct T a table fills: a member of T, or a member of one of
/// T's members (Scene::spec, Scene::solver, Scene::stepping: the libraries' own option structs).
template <class T, class V>
struct Member {
  std::function<V&(T&)> ref;
  std::function<const V&(const T&)> get;
  Member(V T::*m) : ref([m](T& t) -> V& { return t.*m; }), get([m](const T& t) -> const V& { return t.*m; }) {}
  template <class S>
  Member(S T::*part, V S::*m)
      : ref([part, m](T& t) -> V& { return (t.*part).*m; }), get([part, m](const T& t) -> const V& { return (t.*part).*m; }) {}
  /// The value in a default-constructed T: the default the reference documents.
  V fallback() const { return get(T{}); }
};

/// A member of a library struct the scene holds, e.g. in(&Scene::spec, &ProblemSpec::formulation).
template <class T, class S, class V>
Member<T, V> in(S T::*part, V S::*m) {
  return Member<T, V>(part, m);
}

template <class T>
Field<T> flag(std::string key, Member<T, bool> member, std::string meaning) {
  return {key,
          member.fallback() ? "true" : "false",
          std::move(meaning),
          [key, member](const Section& s, T& t) { member.ref(t) = s.boolean(key, member.get(t)); },
          [member](const T& t) { return nlohmann::json(member.get(t)); },
          {}};
}

template <class T>
Field<T> pick(std::string key, Member<T, std::string> member, Names options, std::string what, std::string meaning) {
  std::string list;
  for (const std::string& o : options) list += (list.empty() ? "`" : ", `") + o + "`";
  return {key,
          "`" + in_quotes(member.fallback()) + "`",
          std::move(meaning) + ": " + list,
          [key, member, options, what](const Section& s, T& t) { member.ref(t) = s.choice(key, member.get(t), options, what); },
          [member](const T& t) { return nlohmann::json(member.get(t)); },
          {}};
}

/// An option that is one of the libraries' enums, named by its to_string: `member` a member pointer
/// or a Member, `values` the accepted values (the enum's k… list, or a subset of it).
template <class T, class M, class Values>
Field<T> choose(std::string key, M member_of, const Values& values, std::string what, std::string meaning) {
  using E = typename Values::value_type;
  const Member<T, E> member(member_of);
  const std::vector<E> accepted(values.begin(), values.end());
  std::string list;
  for (const std::string& o : names_of(accepted)) list += (list.empty() ? "`" : ", `") + o + "`";
  return {key,
          "`" + in_quotes(to_string(member.fallback())) + "`",
          std::move(meaning) + ": " + list,
          [key, member, accepted, what](const Section& s, T& t) { member.ref(t) = s.choose(key, member.get(t), accepted, what); },
          [member](const T& t) { return nlohmann::json(to_string(member.get(t))); },
          {}};
}

template <class T>
Field<T> real(std::string key, Member<T, double> member, Bound bound, std::string meaning) {
  return {key,
          number_text(member.fallback()),
          std::move(meaning),
          [key, member, bound](const Section& s, T& t) { member.ref(t) = s.number(key, member.get(t), bound); },
          [member](const T& t) { return nlohmann::json(member.get(t)); },
          {}};
}

template <class T>
Field<T> count(std::string key, Member<T, int> member, int minimum, std::string meaning) {
  return {key,
          std::to_string(member.fallback()),
          std::move(meaning),
          [key, member, minimum](const Section& s, T& t) { member.ref(t) = s.integer(key, member.get(t), minimum); },
          [member](const T& t) { return nlohmann::json(member.get(t)); },
          {}};
}

/// A key its section reads and renders itself.
template <class T>
Field<T> own(std::string key, std::string fallback, std::string meaning, std::string only_for = {}) {
  return {std::move(key), std::move(fallback), std::move(meaning), {}, {}, std::move(only_for)};
}

template <class T>
Field<T> only(Field<T> field, std::string kind) {
  field.only_for = std::move(kind);
  return field;
}

const std::vector<Field<SceneGeometry>>& geometry_fields() {
  using G = SceneGeometry;
  static const std::vector<Field<G>> fields{
      own<G>("mesh", "", "STL/OBJ/PLY/OFF file, relative to the scene file's directory", "mesh"),
      only(real<G>("scale", &G::scale, Bound::positive, "file coordinates × scale + translate"), "mesh"),
      own<G>("translate", "[0, 0, 0]", "added to the scaled file coordinates", "mesh"),
      only(flag<G>("repair", &G::repair, "as `nlgeo check --repair` before solving: stitch cracks, fill every hole"), "mesh"),
      only(choose<G>("fill_holes", &G::fill_holes, std::array{HoleFilling::small, HoleFilling::all, HoleFilling::none}, "hole filling",
                     "holes of an open mesh filled before solving, so that the domain's boundary is a surface of the mesh (CGAL's "
                     "triangulate, refine and fair; report.json `mesh.preparation.holes` lists each with its area and bulge): "
                     "`small` those spanning at most a fifth of their part's bounding-box diagonal, `all` every one (as "
                     "`repair`), `none` leaves them to the winding number's sign"),
           "mesh"),
      only(choose<G>("sign", &G::sign, kSignSources, "sign method",
                     "inside test (`auto`: the exact pseudo-normal for closed meshes, the winding number for open ones)"),
           "mesh"),
      only(choose<G>("backend", &G::backend, kDistanceBackends, "distance backend",
                     "closest-point distances (`exact`) or OpenVDB's values (`vdb`)"),
           "mesh"),
      only(choose<G>("surface", &G::surface, kSurfaceChoices, "surface kind",
                     "what the mesh stands for: the smooth surface through its vertices (s, n, p and curvature from it; edges "
                     "sharper than `crease_angle` stay sharp, planar faces flat), the polyhedron itself, or `auto`: smooth for a "
                     "closed, consistently oriented mesh with `backend = \"exact\"` and `normals = \"smooth\"` (report.json "
                     "`surface` says which, with its area, volume and largest bulge)"),
           "mesh"),
      only(choose<G>("normals", &G::normals, kNormalChoices, "normal kind",
                     "flat surface: the normal the boundary data read, corner normals interpolated across each triangle with "
                     "edges sharper than the crease angle kept, or the facet's own (refused with `surface = \"smooth\"`)"),
           "mesh"),
      only(real<G>("crease_angle", &G::crease_angle, Bound::positive,
                   "degrees; sharper edges stay sharp in the normals, the smooth surface and the layer's crease patches"),
           "mesh"),
      own<G>("shape", "",
             "`interval` (`min`, `max`), `disc` (`center` with z = 0, `radius`), `ball` (`center`, `radius`), `box` "
             "(`min`, `max`), `cylinder` (`center`, `axis`, `radius`, `half_length`), `torus` (`center`, `axis`, "
             "`major_radius`, `minor_radius`)",
             "shape"),
      own<G>("center", "[0, 0, 0]", "shape centre", "shape"),
      own<G>("radius", "", "ball, disc and cylinder radius", "shape"),
      own<G>("min", "", "interval end (a number) or box corner", "shape"),
      own<G>("max", "", "interval end (a number) or box corner", "shape"),
      own<G>("axis", "[0, 0, 1]", "cylinder and torus axis", "shape"),
      own<G>("half_length", "", "half the cylinder's length", "shape"),
      own<G>("major_radius", "", "torus: centre to tube centre", "shape"),
      own<G>("minor_radius", "", "torus: tube radius (< major_radius)", "shape"),
      own<G>("region", "", "[[geometry.region]] rules, below"),
  };
  return fields;
}

const std::vector<Field<SceneRegionRule>>& region_fields() {
  using R = SceneRegionRule;
  static const std::vector<Field<R>> fields{
      own<R>("name", "", "the region's name, as [[problem.boundary]] `region` reads it"),
      own<R>("where", "",
             "expression of x, y, z, nx, ny, nz: the triangles (mesh: centroid and face normal) or closest points (shape) "
             "where it is non-zero belong to the region; rules apply in order after the mesh's groups, a later one wins"),
  };
  return fields;
}

// [discretization] is ProblemSpec's: a key that maps to one of its fields is one row here.
const std::vector<Field<ProblemSpec>>& discretization_fields() {
  using D = ProblemSpec;
  static const std::vector<Field<D>> fields{
      own<D>("h", "required", "grid spacing; grid nodes of meshes sit at h·ijk, the band's lattice"),
      own<D>("delta", "`\"3h\"`", "horizon δ: a length (world units) or a multiple of h (`\"3h\"`, `\"2.5 h\"`)"),
      own<D>("epsilon", "δ", "interface width ε (DDM, CSR, SPH, the kernel layer); a length"),
      pick<D>("kernel", &D::kernel, kKernels, "kernel", "interaction kernel"),
      flag<D>("moment_correction", &D::moment_correction, "exact discrete second moment (asymptotic compatibility)"),
      choose<D>("layer", &D::layer, kLayerChoices, "layer", "vc-local/vc-nonlocal boundary layer (consistent: the default treatment)"),
      choose<D>("layer_kernel", &D::layer_kernel, std::array{LayerKernel::constant, LayerKernel::smooth, LayerKernel::linear},
                "layer kernel", "the kernel layer's profile"),
      real<D>("sigma", &D::sigma, Bound::positive, "the kernel layer's support, in units of ε"),
      flag<D>("cell_average", &D::cell_average, "kernel layer averaged over each cell"),
      flag<D>("cut_cells", &D::cut_cells, "part (2) of the default treatment: cut cells at Γ (Design)"),
      flag<D>("jacobian", &D::jacobian, "kernel layer divided by the curvature Jacobian"),
      flag<D>("tangential_correction", &D::tangential_correction, "part (3): truncated rows' tangential second moment made exact"),
      flag<D>("face_split", &D::face_split,
              "part (5): near edges and corners one layer weight per face, each with its own face's data; false keeps one "
              "closest point per row"),
      flag<D>("reconstruct_boundary_value", &D::reconstruct_boundary_value, "part (4): u(p) on Γ reconstructed for the data"),
      flag<D>("line_of_sight", &D::line_of_sight,
              "points within δ interact only when the segment between them stays in Ω: no heat through gaps of the outside "
              "narrower than δ or around re-entrant corners (report.json `operator.cut_pairs`)"),
      choose<D>("phase", &D::phase, kPhaseFields, "phase", "DDM phase field"),
      flag<D>("source_weight_phase", &D::source_weight_phase, "DDM source weight φ (true) or 1"),
      pick<D>("averaging_kernel", &D::averaging_kernel, {"quintic", "gaussian", "linear"}, "averaging kernel",
              "vc-nonlocal averaging kernel K_μ"),
      own<D>("mu", "0 (= δ)", "vc-nonlocal averaging support μ; a length"),
  };
  return fields;
}

// [problem]'s options are ProblemSpec's and SolverOptions'; its data are SceneProblem's.
const std::vector<Field<Scene>>& problem_fields() {
  using S = Scene;
  static const std::vector<Field<S>> fields{
      choose<S>("formulation", in(&S::spec, &ProblemSpec::formulation), kFormulations, "formulation",
                "the paper's formulations: vc-local (11), vc-nonlocal (14b), ddm (18–20), csr-sph (16b), sph (8a)"),
      own<S>("kappa", "1", "κ(x, y, z) > 0"),
      own<S>("source", "0", "f(x, y, z, t)"),
      own<S>("exact", "none", "u*(x, y, z, t): errors in the report, `error` field"),
      own<S>("boundary", "", "[[problem.boundary]] tables, below; at least one"),
      flag<S>("neumann_correction", in(&S::spec, &ProblemSpec::neumann_correction), "subtract c ζ^b (eq. 22b) for pure Neumann data"),
      choose<S>("nullspace", in(&S::solver, &SolverOptions::nullspace), kNullspaceChoices, "nullspace rule",
                "pure Neumann: fix the mean or the mass of u"),
      real<S>("nullspace_value", in(&S::solver, &SolverOptions::nullspace_value), Bound::any, "the value of that mean or mass"),
      own<S>("tolerance", "1e-10", "CG relative residual (< 1)"),
      count<S>("max_iterations", in(&S::solver, &SolverOptions::max_iterations), 0, "CG iteration limit (0: 20000)"),
      count<S>("max_outer_iterations", in(&S::solver, &SolverOptions::max_outer_iterations), 1,
               "Newton/Picard iteration limit for a flux g that reads u, or vc-nonlocal data"),
      choose<S>("preconditioner", in(&S::solver, &SolverOptions::preconditioner), kPreconditionerChoices, "preconditioner",
                "CG's preconditioner: multigrid (iterations independent of h), jacobi (the diagonal), amg (hypre BoomerAMG on the "
                "assembled nonlocal matrix; builds with PETSc only) or amg-surrogate (BoomerAMG on the 7-point surrogate; builds with "
                "PETSc only)"),
  };
  return fields;
}

const std::vector<Field<SceneBoundary>>& boundary_fields() {
  using B = SceneBoundary;
  static const std::vector<Field<B>> fields{
      own<B>("region", "`\"*\"`", "every region not named elsewhere, or a mesh group or rule name"),
      own<B>("type", "`\"flux\"`", "`flux`, `robin` or `value`"),
      own<B>("g", "", "flux: κ∂u/∂n = g(x, y, z, nx, ny, nz, t, u); a g that reads u is solved by Newton"),
      own<B>("dg_du", "", "flux: ∂g/∂u when g reads u (else a central difference)"),
      own<B>("alpha", "", "robin: α > 0 in κ∂u/∂n = −α(u − u∞)"),
      own<B>("u_inf", "0", "robin: u∞(x, y, z, nx, ny, nz, t), e.g. a solar load by facing"),
      own<B>("value", "", "value: u(x, y, z, nx, ny, nz, t) on the collar of grid points within δ outside the region"),
  };
  return fields;
}

// [time]'s stepping keys are TransientOptions'.
const std::vector<Field<Scene>>& time_fields() {
  using S = Scene;
  static const std::vector<Field<S>> fields{
      own<S>("mode", "`\"steady\"`", "`steady` or `transient`"),
      real<S>("t_end", in(&S::stepping, &TransientOptions::t_end), Bound::positive, "end time"),
      own<S>("dt", "`\"auto\"`", "time step; `auto` = 0.9 of the explicit stability limit (explicit scheme only)"),
      choose<S>("scheme", in(&S::stepping, &TransientOptions::scheme), kTimeSchemes, "time scheme", "time scheme"),
      count<S>("output_every", in(&S::time, &SceneTime::output_every), 0, "a frame every N steps (0: first and last)"),
      own<S>("initial", "0", "u at t = 0 (x, y, z)"),
      real<S>("steady_tolerance", in(&S::stepping, &TransientOptions::steady_tolerance), Bound::non_negative,
              "stop when max|Δu|/dt falls below it (0: never)"),
      flag<S>("force", in(&S::stepping, &TransientOptions::force), "allow dt above the explicit stability limit"),
  };
  return fields;
}

const std::vector<Field<SceneOutput>>& output_fields() {
  using O = SceneOutput;
  static const std::vector<Field<O>> fields{
      own<O>("dir", "`out/<scene name>`", "relative to the current directory; `--out` wins"),
      own<O>("fields", "`[\"solution\"]` (`[\"sdf\"]` without [problem])",
             "any of `sdf`, `normal`, `closest`, `region`, `layer`, `phase`, `kappa`, `solution`, `error`; they decide which "
             "stages run"),
      pick<O>("format", &O::format, {"auto", "vti", "vtp"}, "output format",
              "solve fields on the grid's box (`vti`, NaN off the points) or at the points alone (`vtp`, VTK PolyData); "
              "`auto`: vtp when the box has more than 2²¹ nodes and more than 4 per point (a dense file large and mostly NaN), else vti"),
  };
  return fields;
}

/// The names of a table's keys (only_for: the geometry keys of one kind, "" for all).
template <class T>
Names keys_of(const std::vector<Field<T>>& fields, const std::string& only_for = {}) {
  Names out;
  for (const Field<T>& f : fields)
    if (only_for.empty() || f.only_for == only_for) out.push_back(f.key);
  return out;
}

const Names kGeometryKeys = keys_of(geometry_fields());
const Names kMeshKeys = [] {
  Names keys = keys_of(geometry_fields(), "mesh");
  keys.erase(keys.begin());  // "mesh" itself
  return keys;
}();
const Names kShapeKeys = [] {
  Names keys = keys_of(geometry_fields(), "shape");
  keys.erase(keys.begin());  // "shape" itself
  return keys;
}();
const Names kRegionKeys = keys_of(region_fields());
const Names kDiscretizationKeys = keys_of(discretization_fields());
const Names kProblemKeys = keys_of(problem_fields());
const Names kBoundaryKeys = keys_of(boundary_fields());
const Names kTimeKeys = keys_of(time_fields());
const Names kOutputKeys = keys_of(output_fields());

/// Reads every key of the table that has a reader, in table order.
template <class T>
void read_plain(const Section& s, const std::vector<Field<T>>& fields, T& out) {
  for (const Field<T>& f : fields)
    if (f.read) f.read(s, out);
}

/// The keys with a renderer, into `j`.
template <class T>
void render_plain(const std::vector<Field<T>>& fields, const T& value, nlohmann::json& j) {
  for (const Field<T>& f : fields)
    if (f.render) j[f.key] = f.render(value);
}

/// Top-level keys: the five tables only; a key of some table written at top level says where it belongs.
void check_tables(const Context& ctx, const toml::table& root) {
  std::vector<std::pair<std::uint32_t, std::string>> keys;
  for (auto&& [k, node] : root) keys.emplace_back(node.source().begin.line, k.str());
  std::sort(keys.begin(), keys.end());
  for (const auto& [line, name] : keys) {
    const toml::node& n = *root.get(name);
    const std::string where = ctx.where(name, &n);
    if (contains(kTables, name)) {
      if (!n.is_table())
        Context::fail(where, name, "expected a table, got " + describe(n) + "; write its keys under a [" + name + "] header");
      continue;
    }
    std::string fix = suggestion(name, kTables, "remove it or fix the spelling");
    const std::vector<std::pair<std::string, const Names*>> owners{{"geometry", &kGeometryKeys},
                                                                   {"discretization", &kDiscretizationKeys},
                                                                   {"problem", &kProblemKeys},
                                                                   {"time", &kTimeKeys},
                                                                   {"output", &kOutputKeys}};
    for (const auto& [table, table_keys] : owners)
      if (contains(*table_keys, name)) fix = "'" + name + "' is a key of [" + table + "]: move it under that header";
    Context::fail(where, name,
                  std::string(n.is_table() ? "unknown table" : "unknown key at top level") + "; " + fix +
                      " (tables of a scene: " + joined(kTables) + ")");
  }
}

/// The text each length was given as (or its default), for resolved_json.
struct LengthTexts {
  std::string delta, epsilon, mu;
};

/// A length: a number (world units) or "k h"; `allow_zero` for mu (0 means δ).
double read_length(const Section& s, const std::string& k, const std::string& fallback, double h, bool allow_zero, std::string& text) {
  // A multiple of h must be a length: finite (h = 1e308 makes "3h" infinite).
  auto scaled = [&](const std::string& form, double factor) {
    const double v = factor * h;
    if (!std::isfinite(v))
      s.fail(k, in_quotes(form) + " is not finite: " + number_text(factor) + " x h = " + number_text(factor) + " x " + number_text(h) +
                    " overflows; give h in the units of the part (e.g. h = 0.02)");
    return v;
  };
  const toml::node* n = s.find(k);
  if (n == nullptr) {
    text = fallback;
    return fallback == "0" ? 0.0 : scaled(fallback, *h_multiple(fallback));
  }
  if (n->is_integer() || n->is_floating_point()) {
    const double v = *s.number(k, allow_zero ? Bound::non_negative : Bound::positive);
    text = number_text(v);
    return v;
  }
  if (!n->is_string()) s.wrong_type(k, *n, "a length (a number, or a string such as \"3h\")");
  text = *s.string(k);
  const std::optional<double> factor = h_multiple(text);
  if (!factor) s.fail(k, in_quotes(text) + " is not a length; write a number (world units) or \"3h\" (3 times h)");
  return scaled(text, *factor);
}

SceneGeometry read_geometry(const Context& ctx, const toml::table& root) {
  const Section s(ctx, table_of(root, "geometry"), "geometry", "[geometry]", kGeometryKeys);
  s.check_keys();
  SceneGeometry g;
  const bool has_mesh = s.find("mesh") != nullptr;
  const bool has_shape = s.find("shape") != nullptr;
  if (has_mesh && has_shape) s.fail("shape", "both mesh and shape are given; keep one (a mesh file or an analytic shape)");
  if (!has_mesh && !has_shape)
    Context::fail(s.location(), "geometry",
                  "neither mesh nor shape is given; add mesh = \"path/to/mesh.obj\" or shape = \"ball\" (with center "
                  "and radius) under [geometry]");
  if (has_mesh) {
    for (const std::string& k : kShapeKeys)
      if (s.find(k) != nullptr) s.fail(k, k + " is a shape parameter; remove it (a mesh takes scale and translate)");
    const std::filesystem::path given = s.required_string("mesh", "mesh = \"mesh.obj\"");
    g.mesh = given.is_relative() && !ctx.base.empty() ? (ctx.base / given).lexically_normal() : given;
    std::error_code ec;
    const std::filesystem::file_status status = std::filesystem::status(g.mesh, ec);  // follows symbolic links
    if (!std::filesystem::exists(status))  // a file the scene needs: an input error, not a value's
      throw InputError(s.where("mesh") + ": " + s.key("mesh") + ": mesh file " + in_quotes(g.mesh.string()) +
                       " not found; check the path; it is relative to the scene file's directory (" +
                       (ctx.base.empty() ? std::string(".") : ctx.base.string()) + ")");
    if (!std::filesystem::is_regular_file(status))
      throw InputError(s.where("mesh") + ": " + s.key("mesh") + ": mesh file " + in_quotes(g.mesh.string()) + " is " + file_kind(status) +
                       ", not a regular file; give the path of an STL, OBJ, PLY or OFF file");
    g.translate = s.vector("translate", g.translate, 3, 3);
    read_plain(s, geometry_fields(), g);
    if (g.surface == SurfaceChoice::smooth && g.normals == NormalChoice::face)
      s.fail("normals",
             "\"face\" reads the polyhedron's facets, but surface = \"smooth\" curves them; use surface = \"flat\" for the "
             "polyhedron, or drop normals to read the smooth surface's own");
    if (g.surface == SurfaceChoice::smooth && g.backend == DistanceBackend::vdb)
      s.fail("backend", "\"vdb\" has no closest triangles to move onto the smooth surface; use backend = \"exact\" or surface = \"flat\"");
    if (g.crease_angle > 180.0) s.fail("crease_angle", "must be at most 180 degrees, got " + std::to_string(g.crease_angle));
  } else {
    static const std::map<std::string, Names> parameters{{"interval", {"min", "max"}},
                                                         {"disc", {"center", "radius"}},
                                                         {"ball", {"center", "radius"}},
                                                         {"box", {"min", "max"}},
                                                         {"cylinder", {"center", "axis", "radius", "half_length"}},
                                                         {"torus", {"center", "axis", "major_radius", "minor_radius"}}};
    g.shape = s.choice("shape", "", {"interval", "disc", "ball", "box", "cylinder", "torus"}, "shape");
    for (const std::string& k : kMeshKeys)
      if (s.find(k) != nullptr) s.fail(k, k + " is only for mesh geometries; remove it (give shape parameters in world units)");
    const Names& own = parameters.at(g.shape);
    for (const std::string& k : kShapeKeys)
      if (s.find(k) != nullptr && !contains(own, k))
        s.fail(k, k + " is not a parameter of shape = " + in_quotes(g.shape) + "; remove it (parameters of " + g.shape + ": " +
                      joined(own) + ")");
    if (g.shape == "interval") {
      const auto end = [&s](const std::string& k) {
        if (s.find(k) == nullptr) s.missing(k, k + " = " + (k == "min" ? "0.0" : "1.0"));
        return s.find(k)->is_array() ? s.vector(k, {}, 1, 1)[0] : *s.number(k);
      };
      g.min[0] = end("min");
      g.max[0] = end("max");
      if (!(g.max[0] > g.min[0])) s.fail("max", "must be greater than min; give an interval with min < max");
    } else if (g.shape == "box") {
      if (s.find("min") == nullptr) s.missing("min", "min = [0, 0, 0]");
      if (s.find("max") == nullptr) s.missing("max", "max = [1, 1, 1]");
      g.min = s.vector("min", {}, 3, 3);
      g.max = s.vector("max", {}, 3, 3);
      for (std::size_t k = 0; k < 3; ++k)
        if (!(g.max[k] > g.min[k]))
          s.fail("max", "max[" + std::to_string(k) + "] must be greater than min[" + std::to_string(k) + "]; give a box with min < max");
    } else {
      g.center = s.vector("center", g.center, g.shape == "disc" ? 2 : 3, 3);
      if (g.shape == "disc" && g.center[2] != 0.0)
        s.fail("center", "a disc lies in the plane z = 0, got z = " + number_text(g.center[2]) + "; write center = [x, y] or [x, y, 0]");
      if (g.shape != "torus") g.radius = s.required("radius", "radius = 0.5", Bound::positive);
      if (g.shape == "cylinder" || g.shape == "torus") {
        g.axis = s.vector("axis", g.axis, 3, 3);
        if (norm(g.axis) == 0.0) s.fail("axis", "must not be zero; give a direction such as [0, 0, 1]");
      }
      if (g.shape == "cylinder") g.half_length = s.required("half_length", "half_length = 0.5", Bound::positive);
      if (g.shape == "torus") {
        g.major_radius = s.required("major_radius", "major_radius = 1.0", Bound::positive);
        g.minor_radius = s.required("minor_radius", "minor_radius = 0.25", Bound::positive);
        if (!(g.minor_radius < g.major_radius))
          s.fail("minor_radius",
                 "must be smaller than major_radius (" + number_text(g.major_radius) + "); a horn or spindle torus is not supported");
      }
    }
  }
  const std::vector<const toml::table*> rules = s.tables("region");
  std::map<std::string, std::string> seen;  // name -> where
  for (std::size_t i = 0; i < rules.size(); ++i) {
    const Section r(ctx, rules[i], "geometry.region[" + std::to_string(i) + "]", "[[geometry.region]]", kRegionKeys);
    r.check_keys();
    SceneRegionRule rule;
    rule.name = r.required_string("name", "name = \"hot\"");
    if (rule.name == "*") r.fail("name", "\"*\" is reserved (in [[problem.boundary]] it means every other region); choose another name");
    if (const auto it = seen.find(rule.name); it != seen.end())
      r.fail("name", "region " + in_quotes(rule.name) + " is defined twice (also at " + it->second + "); give each rule its own name");
    seen.emplace(rule.name, r.where("name"));
    if (r.find("where") == nullptr) r.missing("where", "where = \"x > 0\"");
    rule.where = r.expression("where", region_variables());
    g.regions.push_back(std::move(rule));
  }
  return g;
}

ProblemSpec read_discretization(const Context& ctx, const toml::table& root, LengthTexts& texts) {
  const Section s(ctx, table_of(root, "discretization"), "discretization", "[discretization]", kDiscretizationKeys);
  s.check_keys();
  ProblemSpec d;
  d.spacing = s.required("h", "h = 0.02", Bound::positive);
  d.horizon = read_length(s, "delta", "3h", d.spacing, false, texts.delta);
  if (!(d.horizon > d.spacing * (1.0 + 1e-12)))
    s.fail("delta", "the horizon delta = " + number_text(d.horizon) + " is not larger than h = " + number_text(d.spacing) +
                        ": every kernel vanishes at the horizon, so no point would have a neighbour; use delta > h (typically \"3h\")");
  if (s.find("epsilon") != nullptr) {
    d.epsilon = read_length(s, "epsilon", "", d.spacing, false, texts.epsilon);
  } else {
    d.epsilon = d.horizon;
    texts.epsilon = texts.delta;
  }
  read_plain(s, discretization_fields(), d);
  d.mu = read_length(s, "mu", "0", d.spacing, true, texts.mu);
  return d;
}

SceneBoundary read_boundary(const Context& ctx, const toml::table* table, std::size_t index) {
  const Section b(ctx, table, "problem.boundary[" + std::to_string(index) + "]", "[[problem.boundary]]", kBoundaryKeys);
  b.check_keys();
  SceneBoundary out;
  out.where = b.location();
  if (b.find("region") != nullptr) out.region = b.required_string("region", "region = \"*\"");
  out.type = b.choose("type", out.type, {BoundaryKind::flux, BoundaryKind::robin, BoundaryKind::value}, "boundary type");
  static const std::map<std::string, Names> own{{"flux", {"g", "dg_du"}}, {"robin", {"alpha", "u_inf"}}, {"value", {"value"}}};
  for (const auto& [type, keys] : own) {
    if (type == to_string(out.type)) continue;
    for (const std::string& k : keys)
      if (b.find(k) != nullptr)
        b.fail(k, k + " is only for type = " + in_quotes(type) + "; remove it or set type = " + in_quotes(type) + " (keys of a " +
                      to_string(out.type) + " entry: region, type, " + joined(own.at(to_string(out.type))) + ")");
  }
  if (out.type == BoundaryKind::flux) {
    if (b.find("g") == nullptr) b.missing("g", "g = 0 (the flux κ ∂u/∂n)");
    out.g = b.expression("g", boundary_variables());
    out.dg_du = b.expression("dg_du", boundary_variables());
    if (out.dg_du.given() && !reads(out.g, boundary_variables(), "u"))
      b.fail("dg_du", "dg_du is only used when g reads u (a nonlinear flux); remove it or make g depend on u");
  } else if (out.type == BoundaryKind::robin) {
    out.alpha = b.required("alpha", "alpha = 1.0", Bound::positive);
    out.u_inf = b.expression("u_inf", surface_variables());
  } else {
    if (b.find("value") == nullptr) b.missing("value", "value = 0");
    out.value = b.expression("value", surface_variables());
  }
  return out;
}

/// [problem]: its data into scene.problem, its options into scene.spec and scene.solver.
void read_problem(const Context& ctx, const toml::table* table, Scene& scene) {
  const Section s(ctx, table, "problem", "[problem]", kProblemKeys);
  s.check_keys();
  read_plain(s, problem_fields(), scene);
  SceneProblem& p = scene.problem;
  p.kappa = s.expression("kappa", volume_variables());
  if (reads(p.kappa, volume_variables(), "t"))
    s.fail("kappa", "κ must not depend on time t (the operator is assembled once); remove t from the expression");
  p.source = s.expression("source", volume_variables());
  p.exact = s.expression("exact", volume_variables());
  double& tolerance = scene.solver.tolerance;
  tolerance = s.number("tolerance", tolerance, Bound::positive);
  if (!(tolerance < 1.0)) s.fail("tolerance", "must be < 1 (a relative residual), got " + number_text(tolerance) + "; e.g. 1e-10");
  const std::vector<const toml::table*> entries = s.tables("boundary");
  if (entries.empty())
    Context::fail(s.where("boundary"), "problem.boundary",
                  "required: at least one [[problem.boundary]] table; add e.g. [[problem.boundary]] with region = \"*\", "
                  "type = \"flux\", g = 0");
  std::map<std::string, std::size_t> seen;  // region -> index of its entry
  for (std::size_t i = 0; i < entries.size(); ++i) {
    p.boundary.push_back(read_boundary(ctx, entries[i], i));
    const SceneBoundary& b = p.boundary.back();
    if (const auto it = seen.find(b.region); it != seen.end()) {
      const std::string key = "problem.boundary[" + std::to_string(i) + "].region";
      const toml::node* node = entries[i]->get("region");
      Context::fail(ctx.where(key, node != nullptr ? node : entries[i]), key,
                    "region " + in_quotes(b.region) + " already has an entry (problem.boundary[" + std::to_string(it->second) + "] at " +
                        p.boundary[it->second].where + "); merge the two tables or remove one");
    }
    seen.emplace(b.region, i);
  }
}

/// [time]: the mode, frames and initial state into scene.time, the stepping into scene.stepping.
void read_time(const Context& ctx, const toml::table& root, Scene& scene) {
  const Section s(ctx, table_of(root, "time"), "time", "[time]", kTimeKeys);
  s.check_keys();
  SceneTime& t = scene.time;
  t.mode = s.choose("mode", t.mode, {TimeMode::steady, TimeMode::transient}, "time mode");
  if (t.mode == TimeMode::transient && !scene.has_problem)
    s.fail("mode",
           "\"transient\" needs a [problem] to solve; add [problem] with a [[problem.boundary]] table, or set mode = "
           "\"steady\"");
  read_plain(s, time_fields(), scene);
  double& dt = scene.stepping.dt;
  if (const toml::node* n = s.find("dt"); n != nullptr && n->is_string()) {
    if (*s.string("dt") != "auto") s.fail("dt", in_quotes(*s.string("dt")) + " is not a time step; write a number > 0 or \"auto\"");
    dt = 0.0;
  } else if (n != nullptr && !n->is_integer() && !n->is_floating_point()) {
    s.wrong_type("dt", *n, "a number or \"auto\"");
  } else {
    dt = s.number("dt", 0.0, Bound::positive);
  }
  t.initial = s.expression("initial", volume_variables());
  if (reads(t.initial, volume_variables(), "t"))
    s.fail("initial", "the initial state is at t = 0 and must not read t; remove t from the expression");
  // A steady run reads none of the time-stepping keys: given, they would be silently ignored.
  if (t.mode == TimeMode::steady)
    for (const Field<Scene>& f : time_fields())
      if (f.key != "mode" && s.find(f.key) != nullptr)
        s.fail(f.key, "is read only by transient runs, and time.mode is \"steady\"" +
                          std::string(s.find("mode") != nullptr ? "" : " (the default)") +
                          "; add mode = \"transient\" under [time] to step in time, or remove " + f.key);
}

SceneOutput read_output(const Context& ctx, const toml::table& root, const Scene& scene) {
  const Section s(ctx, table_of(root, "output"), "output", "[output]", kOutputKeys);
  s.check_keys();
  SceneOutput o;
  o.dir = s.string("dir").value_or((std::filesystem::path("out") / std::filesystem::path(ctx.file).stem()).string());
  if (o.dir.empty()) s.fail("dir", "must not be empty; write e.g. dir = \"out/run1\" or remove the key");
  o.format = s.choice("format", o.format, {"auto", "vti", "vtp"}, "output format");
  const toml::node* n = s.find("fields");
  if (n == nullptr) {
    o.fields = {scene.has_problem ? "solution" : "sdf"};
    return o;
  }
  const auto* list = n->as_array();
  if (list == nullptr) s.wrong_type("fields", *n, "an array of field names, e.g. [\"sdf\", \"solution\"]");
  for (std::size_t i = 0; i < list->size(); ++i) {
    const toml::node& e = *list->get(i);
    const std::string where = ctx.where("output.fields", &e);
    if (!e.is_string()) Context::fail(where, "output.fields", "expected field names (strings), got " + describe(e));
    const std::string name = e.as_string()->get();
    if (!contains(scene_field_names(), name))
      Context::fail(where, "output.fields",
                    in_quotes(name) + " is not a known field; " + suggestion(name, scene_field_names(), "use one of them") +
                        " (fields: " + joined(scene_field_names()) + ")");
    if (contains(o.fields, name)) Context::fail(where, "output.fields", in_quotes(name) + " is listed twice; remove one");
    if (!scene.has_problem && !contains(kGeometryFields, name))
      Context::fail(where, "output.fields",
                    in_quotes(name) + " needs a [problem]; add one or list only geometry fields (" + joined(kGeometryFields) + ")");
    if (name == "error" && !scene.problem.exact.given())
      Context::fail(where, "output.fields", "\"error\" needs the exact solution; add exact = \"...\" under [problem] or remove \"error\"");
    o.fields.push_back(name);
  }
  return o;
}

/// The expression's text; when absent, its documented default (κ = 1, f = 0, ...) or null.
nlohmann::json expression_json(const SceneExpression& e, const char* fallback = nullptr) {
  if (e.given()) return e.text;
  return fallback != nullptr ? nlohmann::json(fallback) : nlohmann::json(nullptr);
}

/// The whole scene after defaults, as JSON (lengths as numbers plus the text they were given as).
std::string render(const Scene& s, const LengthTexts& texts) {
  nlohmann::json j;
  j["file"] = s.file.string();
  const SceneGeometry& g = s.geometry;
  nlohmann::json regions = nlohmann::json::array();
  for (const SceneRegionRule& r : g.regions) regions.push_back({{"name", r.name}, {"where", r.where.text}});
  j["geometry"] = {{"mesh", g.mesh.string()},
                   {"shape", g.shape},
                   {"center", g.center},
                   {"radius", g.radius},
                   {"min", g.min},
                   {"max", g.max},
                   {"axis", g.axis},
                   {"half_length", g.half_length},
                   {"major_radius", g.major_radius},
                   {"minor_radius", g.minor_radius},
                   {"translate", g.translate},
                   {"region", regions}};
  render_plain(geometry_fields(), g, j["geometry"]);
  const ProblemSpec& d = s.spec;
  j["discretization"] = {
      {"h", d.spacing}, {"delta", d.horizon}, {"delta_text", texts.delta}, {"epsilon", d.epsilon}, {"epsilon_text", texts.epsilon},
      {"mu", d.mu},     {"mu_text", texts.mu}};
  render_plain(discretization_fields(), d, j["discretization"]);
  j["has_problem"] = s.has_problem;
  if (s.has_problem) {
    const SceneProblem& p = s.problem;
    nlohmann::json boundary = nlohmann::json::array();
    for (const SceneBoundary& b : p.boundary) {
      nlohmann::json e{{"region", b.region}, {"type", to_string(b.type)}};
      if (b.type == BoundaryKind::flux) e.update({{"g", expression_json(b.g)}, {"dg_du", expression_json(b.dg_du)}});
      if (b.type == BoundaryKind::robin) e.update({{"alpha", b.alpha}, {"u_inf", expression_json(b.u_inf, "0")}});
      if (b.type == BoundaryKind::value) e["value"] = expression_json(b.value);
      boundary.push_back(std::move(e));
    }
    j["problem"] = {{"kappa", expression_json(p.kappa, "1")},
                    {"source", expression_json(p.source, "0")},
                    {"exact", expression_json(p.exact)},
                    {"boundary", boundary},
                    {"tolerance", s.solver.tolerance}};
    render_plain(problem_fields(), s, j["problem"]);
  } else {
    j["problem"] = nullptr;
  }
  const SceneTime& t = s.time;
  j["time"] = {{"mode", to_string(t.mode)},
               {"dt", s.stepping.dt > 0.0 ? nlohmann::json(s.stepping.dt) : nlohmann::json("auto")},
               {"initial", expression_json(t.initial, "0")}};
  render_plain(time_fields(), s, j["time"]);
  j["output"] = {{"dir", s.output.dir.string()}, {"fields", s.output.fields}, {"format", s.output.format}};
  return j.dump(2);
}

[[noreturn]] void bad_override(const std::string& key, const std::string& message) { throw SceneError("--set: " + key + ": " + message); }

/// Applies one "a.b[1].c=value" to the tree, creating missing tables, and records the dotted key
/// (and every table it created) in `overridden` so that messages about them read "--set".
void apply_override(toml::table& root, const std::string& text, std::set<std::string>& overridden) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos) bad_override(in_quotes(text), "expected key=value; write e.g. --set discretization.h=0.02");
  const std::string key = trimmed(std::string_view(text).substr(0, eq));
  const std::string value = trimmed(std::string_view(text).substr(eq + 1));
  std::vector<std::string> segments;
  for (std::size_t start = 0;;) {
    const std::size_t dot = key.find('.', start);
    segments.push_back(trimmed(std::string_view(key).substr(start, dot == std::string::npos ? std::string::npos : dot - start)));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  toml::table* table = &root;
  std::string path;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    std::string name = segments[i];
    std::optional<std::size_t> index;
    if (const std::size_t open = name.find('['); open != std::string::npos) {
      const std::string digits = name.substr(open + 1, name.size() - open - 2);
      std::size_t parsed = 0;
      const auto result = std::from_chars(digits.data(), digits.data() + digits.size(), parsed);
      if (name.back() != ']' || digits.empty() || result.ec != std::errc{} || result.ptr != digits.data() + digits.size())
        bad_override(in_quotes(key), "bad index in " + in_quotes(name) + "; write e.g. problem.boundary[0].alpha");
      index = parsed;
      name = trimmed(std::string_view(name).substr(0, open));
    }
    if (name.empty()) bad_override(in_quotes(key), "is not a dotted key; write e.g. --set problem.boundary[0].alpha=2");
    path += (path.empty() ? "" : ".") + name;
    const bool last = i + 1 == segments.size();
    toml::node* node = table->get(name);
    if (index) {
      toml::array* array = node != nullptr ? node->as_array() : nullptr;
      if (array == nullptr || !array->is_array_of_tables())
        bad_override(path, node != nullptr ? "is not an array of tables, so it takes no index; write it without [..]"
                                           : "there is no [[" + path + "]] table to index; add one to the scene file");
      const std::size_t n = array->size();
      if (*index >= n)
        bad_override(path + "[" + std::to_string(*index) + "]",
                     "index out of range: there " +
                         (n == 1 ? "is 1 [[" + path + "]] table (index 0)"
                                 : "are " + std::to_string(n) + " [[" + path + "]] tables (indices 0 to " + std::to_string(n - 1) + ")") +
                         "; use an existing index");
      path += "[" + std::to_string(*index) + "]";
      if (last) bad_override(path, "an override sets one key; write e.g. --set " + path + ".KEY=value");
      table = array->get(*index)->as_table();
    } else if (last) {
      if (const std::optional<toml::table> parsed = parse_value(value))
        table->insert_or_assign(name, *parsed->get("v"));
      else
        table->insert_or_assign(name, value);
      overridden.insert(path);
    } else {
      if (node == nullptr) {
        node = table->insert(name, toml::table{}).first->second.as_table();
        overridden.insert(path);
      }
      table = node->as_table();
      if (table == nullptr) bad_override(path, "is " + describe(*node) + ", not a table, so " + in_quotes(key) + " cannot be set");
    }
  }
}

/// Appends a table's keys to the reference.
template <class T>
void add_keys(std::vector<SceneKey>& out, const std::string& table, const std::vector<Field<T>>& fields) {
  for (const Field<T>& f : fields) out.push_back({table, f.key, f.fallback, f.meaning});
}

/// Each table's header row in the reference: how it is written and what to know about it.
const std::vector<std::pair<std::string, std::string>> kTableHeaders{
    {"geometry", "**[geometry]** | | exactly one of `mesh` and `shape`; the mesh keys apply to meshes, the shape keys to shapes"},
    {"geometry.region", "**[[geometry.region]]** | | region rules, any number, in order"},
    {"discretization", "**[discretization]** | |"},
    {"problem", "**[problem]** | | absent: a geometry-only scene"},
    {"problem.boundary", "**[[problem.boundary]]** | | at least one; each `type` reads only its own keys"},
    {"time", "**[time]** | |"},
    {"output", "**[output]** | |"},
};

}  // namespace

Scene parse_scene(std::string_view text, const std::string& name, const std::filesystem::path& base,
                  const std::vector<std::string>& overrides) {
  Context ctx{name, base, {}};
  toml::table root;
  try {
    root = toml::parse(text, std::string_view(name));
  } catch (const toml::parse_error& e) {
    const std::uint32_t line = e.source().begin.line;
    throw InputError(name + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": TOML syntax error: " +
                     std::string(e.description()) + " (column " + std::to_string(e.source().begin.column) + "); fix the TOML syntax there");
  }
  for (const std::string& o : overrides) apply_override(root, o, ctx.overridden);

  check_tables(ctx, root);
  Scene scene;
  scene.file = name;
  LengthTexts texts;
  scene.geometry = read_geometry(ctx, root);
  scene.spec = read_discretization(ctx, root, texts);
  if (const toml::table* problem = table_of(root, "problem")) {
    scene.has_problem = true;
    read_problem(ctx, problem, scene);
  }
  read_time(ctx, root, scene);
  scene.output = read_output(ctx, root, scene);
  scene.resolved_json = render(scene, texts);
  return scene;
}

Scene load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  const std::string text = read_input_file(file, "scene file", "give the .toml file");
  Scene scene = parse_scene(text, file.string(), file.parent_path(), overrides);
  scene.file = file;
  return scene;
}

const std::vector<SceneKey>& scene_keys() {
  static const std::vector<SceneKey> keys = [] {
    std::vector<SceneKey> out;
    add_keys(out, "geometry", geometry_fields());
    add_keys(out, "geometry.region", region_fields());
    add_keys(out, "discretization", discretization_fields());
    add_keys(out, "problem", problem_fields());
    add_keys(out, "problem.boundary", boundary_fields());
    add_keys(out, "time", time_fields());
    add_keys(out, "output", output_fields());
    return out;
  }();
  return keys;
}

std::string scene_reference_markdown() {
  std::string out = "| key | default | meaning |\n|---|---|---|\n";
  for (const auto& [table, header] : kTableHeaders) {
    out += "| " + header + " |\n";
    for (const SceneKey& k : scene_keys())
      if (k.table == table) out += "| `" + k.key + "` | " + k.fallback + " | " + k.meaning + " |\n";
  }
  return out;
}

std::string scene_keys_summary() {
  std::string out;
  for (const auto& [table, header] : kTableHeaders) {
    const bool array = header.rfind("**[[", 0) == 0;
    std::string line = array ? "[[" + table + "]]" : "[" + table + "]";
    for (const SceneKey& k : scene_keys())
      if (k.table == table) line += (line.back() == ']' ? " " : ", ") + k.key;
    out += line + "\n";
  }
  return out;
}

}  // namespace nlgeo::app
