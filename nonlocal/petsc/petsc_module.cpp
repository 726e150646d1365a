#include <mutex>

#include <nlgeo/nonlocal/petsc/petsc_module.hpp>

#ifdef NLGEO_PETSC_MODULE
#include <dlfcn.h>

#include <filesystem>
#elif defined(NLGEO_HAVE_PETSC)
#include <cstring>

#include <nlgeo/nonlocal/petsc/amg_backend.hpp>
#include <nlgeo/nonlocal/petsc/mpi_backend.hpp>
#endif

namespace nlgeo::detail {

namespace {

const std::string kRebuild =
    "install Debian's libpetsc-real-dev and reconfigure with -DNLGEO_WITH_PETSC=ON (on by default when pkg-config finds PETSc)";

#ifdef NLGEO_PETSC_MODULE
/// Any object of this library: dladdr finds the library's file by it.
const char kAnchor = 0;

/// The module next to this library (the build tree and the install prefix keep them together),
/// loaded once and globally: Open MPI loads plugins of its own that look for its symbols there.
void* module_handle(std::string& error) {
  static std::once_flag once;
  static void* handle = nullptr;
  static std::string why;
  std::call_once(once, [] {
    std::filesystem::path path = NLGEO_PETSC_MODULE;
    Dl_info info{};
    if (dladdr(&kAnchor, &info) != 0 && info.dli_fname != nullptr) path = std::filesystem::path(info.dli_fname).parent_path() / path;
    handle = dlopen(path.c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (handle == nullptr) {
      const char* e = dlerror();
      why = "the PETSc module " + path.string() + " did not load (" + (e != nullptr ? e : "?") + "); " + kRebuild;
    }
  });
  error = why;
  return handle;
}
#endif

}  // namespace

void* petsc_entry(const char* name, std::string& error) {
#if defined(NLGEO_PETSC_MODULE)
  void* handle = module_handle(error);
  if (handle == nullptr) return nullptr;
  void* symbol = dlsym(handle, name);
  if (symbol == nullptr) error = "the PETSc module has no entry point " + std::string(name) + "; rebuild nlgeo";
  return symbol;
#elif defined(NLGEO_HAVE_PETSC)
  auto address = [](auto* f) {
    void* p = nullptr;
    std::memcpy(&p, &f, sizeof p);  // a function pointer as an object pointer (POSIX guarantees it)
    return p;
  };
  const std::string wanted = name;
  if (wanted == "nlgeo_amg_create") return address(&nlgeo_amg_create);
  if (wanted == "nlgeo_mpi_create") return address(&nlgeo_mpi_create);
  error = "no PETSc entry point " + wanted;
  return nullptr;
#else
  error = std::string("nlgeo was built without PETSc (") + name + "): " + kRebuild;
  return nullptr;
#endif
}

}  // namespace nlgeo::detail
