#include "geometry/mesh_io.hpp"

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "geometry/atomic_file.hpp"
#include "geometry/errors.hpp"

namespace nlgeo {
namespace {

std::string quoted(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

std::string lower_extension(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext.empty() ? ext : ext.substr(1);
}

std::string read_whole_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open mesh file " + quoted(path) + ": permission denied or unreadable; check the path and its permissions");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

bool starts_with_solid(const std::string& bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  return bytes.compare(i, 5, "solid") == 0;
}

/// Decides how an STL must be read, and rejects the broken cases assimp would mis-read.
/// Returns the bytes assimp should see (BOM stripped).
std::string validated_stl(const std::filesystem::path& path, std::string bytes) {
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xEF &&
      static_cast<unsigned char>(bytes[1]) == 0xBB && static_cast<unsigned char>(bytes[2]) == 0xBF) {
    bytes.erase(0, 3);  // UTF-8 BOM: assimp 5.2 has over-read on it
  }
  if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, sizeof(count));
    const std::uint64_t expected = 84ull + 50ull * count;
    if (expected == bytes.size()) return bytes;  // binary, whatever the header says
    // Not an exact binary size: either ASCII, or a truncated/padded binary file.
    const bool looks_ascii = starts_with_solid(bytes) &&
                             bytes.find("facet") != std::string::npos &&
                             std::none_of(bytes.begin(), bytes.begin() + std::min<std::size_t>(bytes.size(), 4096),
                                          [](char c) { return c == '\0'; });
    if (looks_ascii) return bytes;
    if (count == 0)
      throw InputError("binary STL " + quoted(path) + " declares 0 triangles: the file holds no mesh; re-export it");
    std::ostringstream msg;
    msg << "binary STL " << quoted(path) << " is truncated or corrupt: its header declares " << count
        << " triangles (" << expected << " bytes) but the file holds " << bytes.size()
        << " bytes; re-export or re-download the file";
    throw InputError(msg.str());
  }
  if (starts_with_solid(bytes)) return bytes;
  throw InputError("STL file " + quoted(path) + " is too short (" + std::to_string(bytes.size()) +
                   " bytes) to be a binary STL and is not ASCII STL; it is not a mesh");
}

/// assimp parses "nan"/"inf" in ASCII files inconsistently (sometimes as 0), so scan ASCII files
/// for such tokens ourselves and refuse them with a clear message.
void reject_non_finite_tokens(const std::filesystem::path& path, const std::string& bytes) {
  const std::size_t probe = std::min<std::size_t>(bytes.size(), 8192);
  if (std::count(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(probe), '\0') > 0) return;  // binary
  std::size_t line = 1;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    const char c = bytes[i];
    if (c == '\n') { ++line; continue; }
    if (c != 'n' && c != 'N' && c != 'i' && c != 'I') continue;
    const bool token_start = i == 0 || std::isspace(static_cast<unsigned char>(bytes[i - 1])) || bytes[i - 1] == '-' || bytes[i - 1] == '+';
    if (!token_start) continue;
    auto word_at = [&](const char* w) {
      const std::size_t n = std::strlen(w);
      if (i + n > bytes.size()) return false;
      for (std::size_t k = 0; k < n; ++k)
        if (std::tolower(static_cast<unsigned char>(bytes[i + k])) != w[k]) return false;
      return i + n == bytes.size() || !std::isalnum(static_cast<unsigned char>(bytes[i + n])) ||
             (std::strcmp(w, "inf") == 0 && bytes.compare(i, 8, "infinity") == 0);
    };
    if (word_at("nan") || word_at("inf")) {
      throw InputError("mesh file " + quoted(path) + " has a non-finite coordinate (NaN or infinity) on line " +
                       std::to_string(line) + "; fix or remove that vertex in the source model");
    }
  }
}

/// assimp 5.2's OFF reader clamps an out-of-range face index to the last vertex without an error,
/// so check the indices of a plain "OFF" file (header, counts, vertex lines, face lines) ourselves.
void reject_bad_off_indices(const std::filesystem::path& path, const std::string& bytes) {
  std::istringstream in(bytes);
  std::string line;
  auto next_line = [&]() {  // next non-empty line without its comment
    while (std::getline(in, line)) {
      line = line.substr(0, line.find('#'));
      if (line.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  };
  if (!next_line()) return;
  std::istringstream header(line);
  std::string magic;
  header >> magic;
  if (magic != "OFF") return;  // variants (COFF, NOFF, 4OFF, ...) are left to assimp
  long vertices = -1, faces = -1;
  if (header >> vertices) {
    header >> faces;
  } else {
    if (!next_line()) return;
    std::istringstream(line) >> vertices >> faces;
  }
  if (vertices < 0 || faces < 0) return;  // assimp reports a malformed header itself
  for (long v = 0; v < vertices; ++v)
    if (!next_line()) return;
  for (long f = 0; f < faces && next_line(); ++f) {
    std::istringstream face(line);
    long n = 0;
    face >> n;
    for (long k = 0; k < n; ++k) {
      long idx = 0;
      if (!(face >> idx)) break;
      if (idx < 0 || idx >= vertices)
        throw InputError("mesh file " + quoted(path) + " has a face index " + std::to_string(idx) + " (face " +
                         std::to_string(f) + ") outside its " + std::to_string(vertices) +
                         " vertices; the file is corrupt, re-export it");
    }
  }
}

void append_node(const std::filesystem::path& path, const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                 std::map<std::string, int>& region_index, TriangleMesh& out, std::size_t& skipped) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  for (unsigned m = 0; m < node.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[m]];
    std::string name = mesh.mName.C_Str();
    if (name.empty() && mesh.mMaterialIndex < scene.mNumMaterials) {
      aiString material;
      if (scene.mMaterials[mesh.mMaterialIndex]->Get(AI_MATKEY_NAME, material) == AI_SUCCESS) name = material.C_Str();
      if (name == AI_DEFAULT_MATERIAL_NAME) name.clear();
    }
    if (name.empty()) name = "surface";
    const auto [it, inserted] = region_index.emplace(name, static_cast<int>(out.region_names.size()));
    if (inserted) out.region_names.push_back(name);
    const int region = it->second;

    const int base = static_cast<int>(out.vertices.size());
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D p = transform * mesh.mVertices[v];
      out.vertices.push_back({static_cast<double>(p.x), static_cast<double>(p.y), static_cast<double>(p.z)});
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) { ++skipped; continue; }  // points and lines are not surfaces
      std::array<int, 3> tri{};
      for (int k = 0; k < 3; ++k) {
        const unsigned idx = face.mIndices[k];
        if (idx >= mesh.mNumVertices)
          throw InputError("mesh file " + quoted(path) + " (mesh '" + name + "') has a face index " + std::to_string(idx) +
                           " beyond its " + std::to_string(mesh.mNumVertices) +
                           " vertices; the file is corrupt, re-export it");
        tri[static_cast<std::size_t>(k)] = base + static_cast<int>(idx);
      }
      out.triangles.push_back(tri);
      out.triangle_region.push_back(region);
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) append_node(path, scene, *node.mChildren[c], transform, region_index, out, skipped);
}

}  // namespace

TriangleMesh load_mesh(const std::filesystem::path& path, const MeshLoadOptions& options) {
  if (!(options.scale > 0.0) || !std::isfinite(options.scale))
    throw ParameterError("mesh scale must be a positive finite number, got " + std::to_string(options.scale));
  if (!all_finite(options.translate)) throw ParameterError("mesh translation must be finite");

  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError("mesh file " + quoted(path) + " does not exist; check the path");
  if (std::filesystem::is_directory(path, ec))
    throw InputError(quoted(path) + " is a directory, not a mesh file; give the path of an STL, OBJ, PLY or OFF file");
  std::string bytes = read_whole_file(path);
  if (bytes.empty()) throw InputError("mesh file " + quoted(path) + " is empty (0 bytes); re-export the mesh");

  const std::string ext = lower_extension(path);
  if (ext == "stl") bytes = validated_stl(path, std::move(bytes));
  reject_non_finite_tokens(path, bytes);
  if (ext == "off") reject_bad_off_indices(path, bytes);

  Assimp::Importer importer;
  // Deliberately no FindInvalidData / FindDegenerates / JoinIdenticalVertices (DESIGN.md 9):
  // they drop whole meshes or depend on file units. We validate and weld ourselves.
  const unsigned flags = aiProcess_Triangulate;
  const aiScene* scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), flags, ext.c_str());
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0 || scene->mRootNode == nullptr) {
    std::string reason = importer.GetErrorString();
    if (reason.empty()) reason = "no mesh found";
    throw InputError("cannot read " + quoted(path) + " as a mesh (" + reason +
                     "); supported formats are STL (ASCII or binary), OBJ, PLY and OFF");
  }

  TriangleMesh mesh;
  std::map<std::string, int> region_index;
  std::size_t skipped = 0;
  append_node(path, *scene, *scene->mRootNode, aiMatrix4x4(), region_index, mesh, skipped);
  if (mesh.triangles.empty())
    throw InputError("mesh file " + quoted(path) + " contains no triangles" +
                     (skipped > 0 ? " (only " + std::to_string(skipped) + " points or lines)" : std::string()) +
                     "; export the surface as triangles or polygons");

  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    if (!all_finite(mesh.vertices[v]))
      throw InputError("mesh file " + quoted(path) + " has a non-finite coordinate (NaN or infinity) at vertex " +
                       std::to_string(v) + "; fix or remove that vertex in the source model");
    mesh.vertices[v] = options.scale * mesh.vertices[v] + options.translate;
  }
  bool any_area = false;
  for (std::size_t t = 0; t < mesh.triangles.size() && !any_area; ++t) any_area = triangle_area(mesh, static_cast<int>(t)) > 0.0;
  if (!any_area)
    throw InputError("mesh file " + quoted(path) + " has only zero-area faces (" + std::to_string(mesh.triangles.size()) +
                     " triangles); it encloses nothing; check the export");
  return options.weld ? weld_identical_vertices(mesh) : mesh;
}

void save_mesh(const std::filesystem::path& path, const TriangleMesh& mesh) {
  const std::string ext = lower_extension(path);
  const char* format = ext == "obj" ? "objnomtl" : ext == "stl" ? "stlb" : ext == "ply" ? "plyb" : nullptr;
  if (format == nullptr)
    throw ParameterError("cannot save a mesh as '" + path.string() + "': use a .obj, .stl or .ply file name");
  AtomicFile file(path);  // assimp writes its temporary by path; renamed when complete
  // One assimp mesh per region (OBJ keeps them as named groups; no .mtl: regions are not
  // materials); the scene owns what it points to.
  aiScene scene;
  scene.mRootNode = new aiNode();
  scene.mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene.mNumMaterials = 1;
  const std::size_t regions = std::max<std::size_t>(1, mesh.region_names.size());
  std::vector<std::vector<int>> triangles_of(regions);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    triangles_of[mesh.triangle_region.empty() ? 0 : static_cast<std::size_t>(mesh.triangle_region[t])].push_back(static_cast<int>(t));
  std::vector<aiMesh*> meshes;
  for (std::size_t r = 0; r < regions; ++r) {
    if (triangles_of[r].empty()) continue;
    auto* m = new aiMesh();
    meshes.push_back(m);
    m->mName = mesh.region_names.empty() ? "surface" : mesh.region_names[r];
    m->mMaterialIndex = 0;
    m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    std::map<int, unsigned> local;  // mesh vertex → this region's vertex
    for (int t : triangles_of[r])
      for (int v : mesh.triangles[static_cast<std::size_t>(t)]) local.emplace(v, 0u);
    m->mNumVertices = static_cast<unsigned>(local.size());
    m->mVertices = new aiVector3D[local.size()];
    unsigned next = 0;
    for (auto& [v, index] : local) {
      index = next;
      const Vec3& p = mesh.vertices[static_cast<std::size_t>(v)];
      m->mVertices[next++] = aiVector3D(static_cast<ai_real>(p[0]), static_cast<ai_real>(p[1]), static_cast<ai_real>(p[2]));
    }
    m->mNumFaces = static_cast<unsigned>(triangles_of[r].size());
    m->mFaces = new aiFace[triangles_of[r].size()];
    for (std::size_t f = 0; f < triangles_of[r].size(); ++f) {
      aiFace& face = m->mFaces[f];
      face.mNumIndices = 3;
      face.mIndices = new unsigned[3];
      for (std::size_t k = 0; k < 3; ++k) face.mIndices[k] = local.at(mesh.triangles[static_cast<std::size_t>(triangles_of[r][f])][k]);
    }
  }
  scene.mNumMeshes = static_cast<unsigned>(meshes.size());
  scene.mMeshes = new aiMesh*[meshes.size()];
  scene.mRootNode->mNumMeshes = scene.mNumMeshes;
  scene.mRootNode->mMeshes = new unsigned[meshes.size()];
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    scene.mMeshes[i] = meshes[i];
    scene.mRootNode->mMeshes[i] = static_cast<unsigned>(i);
  }

  Assimp::Exporter exporter;
  if (exporter.Export(&scene, format, file.temporary().string()) != AI_SUCCESS)
    throw OutputError("cannot write " + quoted(path) + ": " + exporter.GetErrorString());
  file.commit();
}

}  // namespace nlgeo
