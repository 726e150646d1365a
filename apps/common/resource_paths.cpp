#include "apps/common/resource_paths.hpp"

#include <system_error>

namespace nlgeo::app {

namespace {

/// PREFIX/share/nlgeo for a binary in PREFIX/bin, when that folder exists; empty otherwise (the
/// build tree, or a system without /proc).
std::filesystem::path installed_share() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const std::filesystem::path share = exe.parent_path() / NLGEO_BIN_TO_SHARE;
  if (!std::filesystem::is_directory(share / "data", ec)) return {};
  return share.lexically_normal();
}

std::filesystem::path resource(const char* name, const char* source_fallback) {
  const std::filesystem::path share = installed_share();
  return share.empty() ? std::filesystem::path(source_fallback) : share / name;
}

}  // namespace

std::filesystem::path data_dir() { return resource("data", NLGEO_SOURCE_DATA_DIR); }

std::filesystem::path scripts_dir() { return resource("scripts", NLGEO_SOURCE_SCRIPTS_DIR); }

}  // namespace nlgeo::app
