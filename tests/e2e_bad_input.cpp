// The committed bad-input corpus (tests/data/bad/manifest.toml): one test per [[case]], each a run
// of the nlgeo executable that must be refused cleanly. Every case asserts
//   - the exit code of its class: input 1, usage 2, parameter 3, output 4;
//   - exactly one stderr line starting with "nlgeo: error:", containing every word of the case;
//   - nothing written: the scratch directory (the run's working directory, also {tmp}) holds
//     exactly what the case's setup put there, and tests/data/bad is unchanged (same names, sizes
//     and modification times; anything a run adds or changes there is undone, and the case fails);
//   - wall time < 2 s and peak RSS (wait4's ru_maxrss; see run_nlgeo for when it is masked) < 300 MB,
//     both scaled by kSanitizerFactor when this suite is built with AddressSanitizer.
// A child still running after 10 s (or above a safety RSS far beyond the limit) is killed and
// its case fails, so a hang never stalls the suite. Each case's figures are recorded as test
// properties (--gtest_output=json/xml) and printed as one "[ bad-input ]" line; a table of all
// of them follows the last case.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

#if defined(__SANITIZE_ADDRESS__)
#define NLGEO_BAD_INPUT_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define NLGEO_BAD_INPUT_ASAN 1
#endif
#endif

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

#ifdef NLGEO_BAD_INPUT_ASAN
/// ASan's shadow memory, quarantine and instrumented code; measured on this corpus (see the
/// summary table of a `scripts/setup.sh sanitize` run), applied only to ASan builds.
constexpr double kSanitizerFactor = 3.0;
constexpr const char* kBuildKind = "ASan";
#else
constexpr double kSanitizerFactor = 1.0;
constexpr const char* kBuildKind = "plain";
#endif

constexpr double kMaxSeconds = 2.0 * kSanitizerFactor;
constexpr double kMaxRssMB = 300.0 * kSanitizerFactor;
constexpr double kKillAfterSeconds = 10.0;                     // never scaled: the suite must not hang
constexpr double kKillAboveRssMB = 2048.0 * kSanitizerFactor;  // keeps a runaway allocation off the machine

const fs::path& bad_dir() {
  static const fs::path dir = fs::path(NLGEO_SOURCE_DIR) / "tests" / "data" / "bad";
  return dir;
}

// ---- the manifest --------------------------------------------------------------------------------

struct SetupEntry {
  enum class Kind { file, directory, symlink, fifo } kind = Kind::file;
  std::string path;    // relative to {tmp}
  std::string text;    // file contents
  std::string target;  // a symlink's target (absolute, e.g. /dev/zero)
};

struct Case {
  std::string name;
  std::vector<std::string> args;
  std::string klass;
  int expected_exit = -1;
  std::vector<std::string> words;
  std::vector<SetupEntry> setup;
  std::string note;
  std::string manifest_error;  // set on the single placeholder case when the manifest is unusable
};

int exit_code_of(const std::string& klass) {
  if (klass == "input") return 1;
  if (klass == "usage") return 2;
  if (klass == "parameter") return 3;
  if (klass == "output") return 4;
  return -1;
}

std::string where(const toml::node& n) { return "manifest.toml:" + std::to_string(n.source().begin.line); }

[[noreturn]] void manifest_fail(const toml::node& n, const std::string& message) { throw std::runtime_error(where(n) + ": " + message); }

std::vector<std::string> strings_of(const toml::table& t, const std::string& key, bool required) {
  std::vector<std::string> out;
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) manifest_fail(t, "case without '" + key + "'");
    return out;
  }
  const toml::array* a = n->as_array();
  if (a == nullptr) manifest_fail(*n, "'" + key + "' must be an array of strings");
  for (const toml::node& e : *a) {
    if (!e.is_string()) manifest_fail(e, "'" + key + "' must hold strings only");
    out.push_back(e.as_string()->get());
  }
  return out;
}

std::string string_of(const toml::table& t, const std::string& key, bool required) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) manifest_fail(t, "case without '" + key + "'");
    return {};
  }
  if (!n->is_string()) manifest_fail(*n, "'" + key + "' must be a string");
  return n->as_string()->get();
}

std::vector<Case> parse_manifest() {
  const fs::path file = bad_dir() / "manifest.toml";
  toml::table root;
  try {
    root = toml::parse_file(file.string());
  } catch (const toml::parse_error& e) {
    throw std::runtime_error(file.string() + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
  }
  for (auto&& [k, v] : root)
    if (k.str() != "case") manifest_fail(v, "unknown top-level key '" + std::string(k.str()) + "' (only [[case]] tables)");
  const toml::array* cases = root["case"].as_array();
  if (cases == nullptr || cases->empty()) throw std::runtime_error(file.string() + ": no [[case]] tables");
  static const std::set<std::string> keys{"name", "args", "class", "words", "setup", "note"};
  std::vector<Case> out;
  std::set<std::string> names;
  for (const toml::node& node : *cases) {
    const toml::table* t = node.as_table();
    if (t == nullptr) manifest_fail(node, "each case must be a [[case]] table");
    for (auto&& [k, v] : *t)
      if (keys.count(std::string(k.str())) == 0)
        manifest_fail(v, "unknown key '" + std::string(k.str()) + "' (keys: name, args, class, words, setup, note)");
    Case c;
    c.name = string_of(*t, "name", true);
    if (c.name.empty() ||
        !std::all_of(c.name.begin(), c.name.end(), [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_'; }))
      manifest_fail(*t, "name '" + c.name + "' must be non-empty and of [A-Za-z0-9_] (it names the test)");
    if (!names.insert(c.name).second) manifest_fail(*t, "duplicate case name '" + c.name + "'");
    c.args = strings_of(*t, "args", true);
    c.klass = string_of(*t, "class", true);
    c.expected_exit = exit_code_of(c.klass);
    if (c.expected_exit < 0) manifest_fail(*t->get("class"), "class '" + c.klass + "' is not one of input, usage, parameter, output");
    c.words = strings_of(*t, "words", true);
    if (c.words.empty()) manifest_fail(*t, "case '" + c.name + "' has no words");
    for (const std::string& w : c.words)
      if (w.empty()) manifest_fail(*t->get("words"), "empty word in case '" + c.name + "'");
    c.note = string_of(*t, "note", false);
    if (const toml::node* s = t->get("setup")) {
      const toml::array* a = s->as_array();
      if (a == nullptr)
        manifest_fail(
            *s, "'setup' must be an array of {dir = ...}, {file = ..., text = ...}, {symlink = ..., target = ...} or {fifo = ...} tables");
      for (const toml::node& e : *a) {
        const toml::table* st = e.as_table();
        if (st == nullptr) manifest_fail(e, "setup entries are tables");
        SetupEntry entry;
        static const std::vector<std::pair<std::string, SetupEntry::Kind>> kinds{{"dir", SetupEntry::Kind::directory},
                                                                                 {"file", SetupEntry::Kind::file},
                                                                                 {"symlink", SetupEntry::Kind::symlink},
                                                                                 {"fifo", SetupEntry::Kind::fifo}};
        int named = 0;
        for (const auto& [key, kind] : kinds)
          if (st->contains(key)) {
            ++named;
            entry.kind = kind;
            entry.path = string_of(*st, key, true);
          }
        if (named != 1) manifest_fail(e, "a setup entry has exactly one of 'dir', 'file', 'symlink' and 'fifo'");
        for (auto&& [k, v] : *st)
          if (k.str() != "dir" && k.str() != "file" && k.str() != "symlink" && k.str() != "fifo" && k.str() != "text" &&
              k.str() != "target")
            manifest_fail(v, "unknown setup key '" + std::string(k.str()) + "'");
        entry.text = string_of(*st, "text", false);
        entry.target = string_of(*st, "target", entry.kind == SetupEntry::Kind::symlink);
        if (entry.kind != SetupEntry::Kind::file && st->contains("text")) manifest_fail(e, "only a 'file' setup entry takes text");
        if (entry.kind != SetupEntry::Kind::symlink && st->contains("target"))
          manifest_fail(e, "only a 'symlink' setup entry takes a target");
        const fs::path p(entry.path);
        if (entry.path.empty() || p.is_absolute() || std::any_of(p.begin(), p.end(), [](const fs::path& part) { return part == ".."; }))
          manifest_fail(e, "setup path '" + entry.path + "' must be relative and stay inside {tmp}");
        c.setup.push_back(std::move(entry));
      }
    }
    out.push_back(std::move(c));
  }
  return out;
}

/// The cases, or one failing placeholder naming the problem (a broken manifest must fail the suite,
/// not abort it during static initialisation).
std::vector<Case> load_cases() {
  try {
    return parse_manifest();
  } catch (const std::exception& e) {
    Case c;
    c.name = "manifest";
    c.manifest_error = e.what();
    return {c};
  }
}

// ---- directory snapshots ---------------------------------------------------------------------------

struct Entry {
  bool directory = false;
  std::uintmax_t size = 0;
  fs::file_time_type mtime{};
  std::string bytes;  // contents of files (the corpus is small), to undo changes
};

/// Every entry below `root` (hidden ones included), keyed by its relative path.
std::map<std::string, Entry> snapshot(const fs::path& root, bool with_bytes) {
  std::map<std::string, Entry> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::none, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    Entry e;
    const fs::file_status st = it->symlink_status(ec);
    e.directory = fs::is_directory(st);
    if (!e.directory) {
      e.size = it->file_size(ec);
      if (with_bytes) {
        std::ifstream in(it->path(), std::ios::binary);
        std::ostringstream buffer;
        buffer << in.rdbuf();
        e.bytes = buffer.str();
      }
    }
    e.mtime = it->last_write_time(ec);
    out.emplace(fs::relative(it->path(), root, ec).generic_string(), std::move(e));
  }
  return out;
}

/// Differences between two snapshots as readable lines (at most `limit`, then a count).
std::vector<std::string> differences(const std::map<std::string, Entry>& before, const std::map<std::string, Entry>& after,
                                     bool compare_mtime, std::size_t limit = 12) {
  std::vector<std::string> lines;
  std::size_t total = 0;
  auto add = [&](const std::string& line) {
    if (++total <= limit) lines.push_back(line);
  };
  for (const auto& [path, e] : after) {
    const auto it = before.find(path);
    if (it == before.end()) {
      add("added " + std::string(e.directory ? "directory " : "file ") + path +
          (e.directory ? "" : " (" + std::to_string(e.size) + " bytes)"));
    } else if (it->second.directory != e.directory) {
      add("changed type: " + path);
    } else if (!e.directory && it->second.size != e.size) {
      add("changed size: " + path + " " + std::to_string(it->second.size) + " -> " + std::to_string(e.size) + " bytes");
    } else if (compare_mtime && !e.directory && it->second.mtime != e.mtime) {
      add("changed modification time: " + path);
    }
  }
  for (const auto& [path, e] : before)
    if (after.count(path) == 0) add("removed " + path);
  if (total > limit) lines.push_back("... and " + std::to_string(total - limit) + " more");
  return lines;
}

/// The corpus as it was before the first case ran.
const std::map<std::string, Entry>& corpus_before() {
  static const std::map<std::string, Entry> s = snapshot(bad_dir(), true);
  return s;
}

/// Puts tests/data/bad back as it was: removes what a run added, rewrites what it changed.
void restore_corpus(const std::map<std::string, Entry>& after) {
  std::error_code ec;
  const auto& before = corpus_before();
  for (const auto& [path, e] : after)
    if (before.count(path) == 0) fs::remove_all(bad_dir() / path, ec);
  for (const auto& [path, e] : before) {
    const fs::path p = bad_dir() / path;
    if (e.directory) {
      fs::create_directories(p, ec);
      continue;
    }
    const auto it = after.find(path);
    if (it != after.end() && !it->second.directory && it->second.size == e.size && it->second.mtime == e.mtime) continue;
    if (it != after.end() && it->second.directory) fs::remove_all(p, ec);
    {
      std::ofstream out(p, std::ios::binary | std::ios::trunc);
      out.write(e.bytes.data(), static_cast<std::streamsize>(e.bytes.size()));
    }
    fs::last_write_time(p, e.mtime, ec);
  }
}

// ---- running the binary ---------------------------------------------------------------------------

struct ChildRun {
  bool spawned = false;
  std::string spawn_error;
  bool exited = false;
  int exit_code = -1;
  int signal = 0;
  bool killed_slow = false;
  bool killed_memory = false;
  double seconds = 0.0;
  double max_rss_mb = 0.0;
  bool rss_polled = false;  // max_rss_mb is the last VmHWM read while running, not ru_maxrss
  std::string out, err;
};

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

/// VmRSS and VmHWM (the high-water mark of the current image) of a running process in MB; zeros
/// when they cannot be read (the process is gone). No heap allocation: this runs every poll, and
/// under ASan freed blocks stay resident in the quarantine.
struct Resident {
  double now_mb = 0.0, peak_mb = 0.0;
};
Resident resident_of(pid_t pid) {
  Resident r;
  char path[64];
  std::snprintf(path, sizeof path, "/proc/%d/status", static_cast<int>(pid));
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return r;
  char text[8192];
  const ssize_t n = ::read(fd, text, sizeof text - 1);
  ::close(fd);
  if (n <= 0) return r;
  text[n] = '\0';
  if (const char* rss = std::strstr(text, "\nVmRSS:")) r.now_mb = std::strtod(rss + 7, nullptr) / 1024.0;  // kB
  if (const char* hwm = std::strstr(text, "\nVmHWM:")) r.peak_mb = std::strtod(hwm + 7, nullptr) / 1024.0;
  return r;
}

/// This process's own peak RSS in MB.
double own_peak_rss_mb() {
  struct rusage self {};
  ::getrusage(RUSAGE_SELF, &self);
  return static_cast<double>(self.ru_maxrss) / 1024.0;
}

/// Runs NLGEO_BINARY with `args` in `cwd` (posix_spawn in its own process group, stdin from
/// /dev/null, stdout and stderr into files of `capture`), polling wait4() until it ends; kills
/// the group after kKillAfterSeconds or above kKillAboveRssMB.
ChildRun run_nlgeo(const fs::path& cwd, const std::vector<std::string>& args, const fs::path& capture) {
  ChildRun r;
  const std::string out_path = (capture / "stdout").string(), err_path = (capture / "stderr").string();
  std::vector<std::string> argv_strings{NLGEO_BINARY};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : argv_strings) argv.push_back(s.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  posix_spawn_file_actions_init(&actions);
  posix_spawnattr_init(&attr);
  posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  sigset_t no_signals, default_signals;
  sigemptyset(&no_signals);
  sigemptyset(&default_signals);
  sigaddset(&default_signals, SIGINT);
  sigaddset(&default_signals, SIGTERM);
  sigaddset(&default_signals, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &no_signals);
  posix_spawnattr_setsigdefault(&attr, &default_signals);
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);

  // Linux starts a child's ru_maxrss at the high-water mark of the image it replaced at exec,
  // which for posix_spawn's vfork is this process: ru_maxrss is the child's own figure only when
  // it exceeds our peak (in plain builds this process is far smaller than nlgeo; under ASan it
  // grows past it). Otherwise the child's VmHWM, polled while it runs, is the figure.
  double polled_peak_mb = 0.0;
  pid_t pid = 0;
  const auto start = Clock::now();
  const int rc = posix_spawn(&pid, NLGEO_BINARY, &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    r.spawn_error = std::string("posix_spawn ") + NLGEO_BINARY + ": " + std::strerror(rc);
    return r;
  }
  r.spawned = true;

  int status = 0;
  struct rusage usage {};
  for (;;) {
    const pid_t done = ::wait4(pid, &status, WNOHANG, &usage);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) {
      r.spawn_error = std::string("wait4: ") + std::strerror(errno);
      return r;
    }
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    const bool slow = elapsed > kKillAfterSeconds;
    const Resident now = resident_of(pid);
    polled_peak_mb = std::max(polled_peak_mb, now.peak_mb);
    const bool fat = !slow && now.now_mb > kKillAboveRssMB;
    if (slow || fat) {
      ::kill(-pid, SIGKILL);
      ::kill(pid, SIGKILL);
      r.killed_slow = slow;
      r.killed_memory = fat;
      while (::wait4(pid, &status, 0, &usage) < 0 && errno == EINTR) {
      }
      break;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const double ru_maxrss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
  r.rss_polled = !(ru_maxrss_mb > own_peak_rss_mb());                         // our peak now >= our peak at the exec
  r.max_rss_mb = r.rss_polled ? polled_peak_mb : ru_maxrss_mb;
  r.exited = WIFEXITED(status);
  r.exit_code = r.exited ? WEXITSTATUS(status) : -1;
  r.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  r.out = read_file(out_path);
  r.err = read_file(err_path);
  return r;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::string first_lines(const std::string& text, std::size_t n = 6) {
  const std::vector<std::string> lines = lines_of(text);
  std::string out;
  for (std::size_t i = 0; i < lines.size() && i < n; ++i) out += "    | " + lines[i].substr(0, 400) + "\n";
  if (lines.size() > n) out += "    | ... (" + std::to_string(lines.size() - n) + " more lines)\n";
  return out.empty() ? "    | (nothing)\n" : out;
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

/// A fresh directory under the system temp dir, removed with everything in it at scope exit.
class Scratch {
 public:
  explicit Scratch(const std::string& tag) {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() / ("nlgeo-bad-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// ---- the summary ------------------------------------------------------------------------------------

struct Row {
  std::string name, klass;
  int expected = 0;
  std::string outcome;  // "exit N", "killed (10 s)", ...
  double seconds = 0.0, rss_mb = 0.0;
  bool rss_polled = false;
  bool passed = false;
};

std::vector<Row>& rows() {
  static std::vector<Row> r;
  return r;
}

class SummaryPrinter : public ::testing::Environment {
 public:
  void TearDown() override {
    if (rows().empty()) return;
    double max_s = 0.0, max_mb = 0.0;
    std::string slowest, fattest;
    int passed = 0, polled = 0;
    std::printf("\n[ bad-input ] %zu cases, %s build, limits %.1f s and %.0f MB (factor %.1f)\n", rows().size(), kBuildKind, kMaxSeconds,
                kMaxRssMB, kSanitizerFactor);
    std::printf("[ bad-input ] %-36s %-9s %-6s %-16s %8s %9s\n", "case", "class", "wanted", "got", "seconds", "peak MB");
    for (const Row& r : rows()) {
      std::printf("[ bad-input ] %-36s %-9s exit %-1d %-16s %8.3f %9.1f%s %s\n", r.name.c_str(), r.klass.c_str(), r.expected,
                  r.outcome.c_str(), r.seconds, r.rss_mb, r.rss_polled ? "*" : " ", r.passed ? "pass" : "FAIL");
      polled += r.rss_polled ? 1 : 0;
      passed += r.passed ? 1 : 0;
      if (r.seconds > max_s && r.outcome.rfind("killed", 0) != 0) max_s = r.seconds, slowest = r.name;
      if (r.rss_mb > max_mb) max_mb = r.rss_mb, fattest = r.name;
    }
    if (polled > 0)
      std::printf(
          "[ bad-input ] * %d peak RSS figures are the child's VmHWM polled every 0.5 ms (its wait4 ru_maxrss was masked by this "
          "process's own peak, %.1f MB)\n",
          polled, own_peak_rss_mb());
    std::printf("[ bad-input ] %d of %zu pass; slowest completed run %.3f s (%s), largest peak RSS %.1f MB (%s)\n", passed, rows().size(),
                max_s, slowest.c_str(), max_mb, fattest.c_str());
    std::fflush(stdout);
  }
};

const ::testing::Environment* const kSummary = ::testing::AddGlobalTestEnvironment(new SummaryPrinter);

// ---- the test ---------------------------------------------------------------------------------------

/// How GoogleTest shows a parameter: its name and command line, not its bytes.
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.name << " (" << c.klass << "):";
  for (const std::string& a : c.args) *os << ' ' << a;
}

class BadInput : public ::testing::TestWithParam<Case> {};

TEST_P(BadInput, IsRefusedCleanly) {
  const Case& c = GetParam();
  ASSERT_TRUE(c.manifest_error.empty()) << "tests/data/bad/manifest.toml is unusable: " << c.manifest_error;
  const auto& corpus = corpus_before();  // taken before the first case runs
  ASSERT_FALSE(corpus.empty()) << "no corpus at " << bad_dir();
  if (!c.note.empty()) RecordProperty("note", c.note);

  Scratch scratch(c.name);
  Scratch capture(c.name + "-streams");
  const fs::path& tmp = scratch.path();
  for (const SetupEntry& s : c.setup) {
    const fs::path p = tmp / s.path;
    fs::create_directories(s.kind == SetupEntry::Kind::directory ? p : p.parent_path());
    if (s.kind == SetupEntry::Kind::file) {
      std::ofstream out(p, std::ios::binary);
      out << s.text;
      ASSERT_TRUE(out.good()) << "setup could not write " << p;
    } else if (s.kind == SetupEntry::Kind::symlink) {
      fs::create_symlink(s.target, p);
    } else if (s.kind == SetupEntry::Kind::fifo) {
      ASSERT_EQ(mkfifo(p.c_str(), 0600), 0) << "setup could not make the FIFO " << p;
    }
  }
  const auto scratch_before = snapshot(tmp, false);

  std::vector<std::string> args;
  for (const std::string& a : c.args) args.push_back(replaced(replaced(a, "{bad}", bad_dir().string()), "{tmp}", tmp.string()));
  std::string command = "nlgeo";
  for (const std::string& a : args) command += " " + a;

  const ChildRun r = run_nlgeo(tmp, args, capture.path());
  ASSERT_TRUE(r.spawned) << r.spawn_error;

  std::string outcome;
  if (r.killed_slow)
    outcome = "killed (>10 s)";
  else if (r.killed_memory)
    outcome = "killed (memory)";
  else if (r.exited)
    outcome = "exit " + std::to_string(r.exit_code);
  else
    outcome = "signal " + std::to_string(r.signal);
  RecordProperty("outcome", outcome);
  RecordProperty("wall_seconds", std::to_string(r.seconds));
  RecordProperty("peak_rss_mb", std::to_string(r.max_rss_mb));
  RecordProperty("peak_rss_source", r.rss_polled ? "VmHWM polled every 0.5 ms" : "wait4 ru_maxrss");
  std::printf("[ bad-input ] %s: %s (want exit %d), %.3f s, %.1f MB%s\n", c.name.c_str(), outcome.c_str(), c.expected_exit, r.seconds,
              r.max_rss_mb, r.rss_polled ? " (polled VmHWM)" : "");
  std::fflush(stdout);

  // Every broken promise of the case, reported together with the run in one failure.
  std::vector<std::string> problems;
  auto fmt = [](double v, const char* unit) {
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.3f %s", v, unit);
    return std::string(buffer);
  };

  // The exit code of the class.
  if (r.killed_slow)
    problems.push_back("still running after " + fmt(kKillAfterSeconds, "s") + ": killed");
  else if (r.killed_memory)
    problems.push_back("resident memory passed " + fmt(kKillAboveRssMB, "MB") + ": killed");
  else if (!r.exited)
    problems.push_back("killed by signal " + std::to_string(r.signal) + " (" + strsignal(r.signal) + ")");
  else if (r.exit_code != c.expected_exit)
    problems.push_back("exit code " + std::to_string(r.exit_code) + ", want " + std::to_string(c.expected_exit) + " (class " + c.klass +
                       ")");

  // Exactly one "nlgeo: error:" line, holding every word.
  std::vector<std::string> error_lines;
  for (const std::string& line : lines_of(r.err))
    if (line.rfind("nlgeo: error:", 0) == 0) error_lines.push_back(line);
  if (error_lines.size() != 1) problems.push_back(std::to_string(error_lines.size()) + " lines start with 'nlgeo: error:', want exactly 1");
  if (!error_lines.empty()) {
    std::string missing;
    for (const std::string& w : c.words)
      if (error_lines.front().find(w) == std::string::npos) missing += " '" + w + "'";
    if (!missing.empty()) problems.push_back("missing from the error line:" + missing);
  } else {
    std::string all;
    for (const std::string& w : c.words) all += " '" + w + "'";
    problems.push_back("no error line to hold the words" + all);
  }

  // Nothing written: the scratch directory as setup left it, the corpus unchanged.
  for (const std::string& line : differences(scratch_before, snapshot(tmp, false), false)) problems.push_back("left in {tmp}: " + line);
  const auto corpus_after = snapshot(bad_dir(), false);
  const std::vector<std::string> corpus_changes = differences(corpus, corpus_after, true);
  if (!corpus_changes.empty()) {
    restore_corpus(corpus_after);
    for (const std::string& line : corpus_changes) problems.push_back("tests/data/bad changed (now restored): " + line);
  }

  // Cheap to refuse.
  if (!r.killed_slow && !(r.seconds < kMaxSeconds))
    problems.push_back("wall time " + fmt(r.seconds, "s") + ", limit " + fmt(kMaxSeconds, "s") + " (" + kBuildKind + " build)");
  if (!(r.max_rss_mb < kMaxRssMB))
    problems.push_back("peak RSS " + fmt(r.max_rss_mb, "MB") + ", limit " + fmt(kMaxRssMB, "MB") + " (" + kBuildKind + " build)");

  if (!problems.empty()) {
    std::string message = c.name + ":";
    for (const std::string& p : problems) message += "\n  - " + p;
    message +=
        "\n  $ " + command + "\n    (in " + tmp.string() + ")\n  stderr:\n" + first_lines(r.err) + "  stdout:\n" + first_lines(r.out, 3);
    if (!c.note.empty()) message += "  note: " + c.note + "\n";
    ADD_FAILURE() << message;
  }
  rows().push_back({c.name, c.klass, c.expected_exit, outcome, r.seconds, r.max_rss_mb, r.rss_polled, problems.empty()});
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput, ::testing::ValuesIn(load_cases()),
                         [](const ::testing::TestParamInfo<Case>& param) { return param.param.name; });

}  // namespace
