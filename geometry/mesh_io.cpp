#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/input_file.hpp>
#include <nlgeo/geometry/mesh_file_check.hpp>
#include <nlgeo/geometry/mesh_io.hpp>

namespace nlgeo {
namespace {

std::string quoted(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

std::string lower_extension(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext.empty() ? ext : ext.substr(1);
}

/// Every face of every mesh names at least one vertex, all of them in range.
void check_faces(const std::filesystem::path& path, const aiScene& scene) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[m];
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices == 0 || face.mIndices == nullptr)
        throw InputError("mesh file " + quoted(path) + " has a face with no vertices (face " + std::to_string(f) +
                         "); the file is corrupt, re-export it");
      for (unsigned k = 0; k < face.mNumIndices; ++k)
        if (face.mIndices[k] >= mesh.mNumVertices)
          throw InputError("mesh file " + quoted(path) + " has a face index " + std::to_string(face.mIndices[k]) + " (face " +
                           std::to_string(f) + ") beyond its " + std::to_string(mesh.mNumVertices) +
                           " vertices; the file is corrupt, re-export it");
    }
  }
}

void check_load_options(const MeshLoadOptions& options) {
  if (!(options.scale > 0.0) || !std::isfinite(options.scale))
    throw ParameterError("mesh scale must be a positive finite number, got " + std::to_string(options.scale));
  if (!all_finite(options.translate)) throw ParameterError("mesh translation must be finite");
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
      if (face.mNumIndices != 3) {
        ++skipped;
        continue;
      }  // points and lines are not surfaces
      std::array<int, 3> tri{};
      for (int k = 0; k < 3; ++k) {
        const unsigned idx = face.mIndices[k];
        if (idx >= mesh.mNumVertices)
          throw InputError("mesh file " + quoted(path) + " (mesh '" + name + "') has a face index " + std::to_string(idx) + " beyond its " +
                           std::to_string(mesh.mNumVertices) + " vertices; the file is corrupt, re-export it");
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
  check_load_options(options);
  return load_mesh_from_memory(read_input_file(path, "mesh file", "give the path of an STL, OBJ, PLY or OFF file"), lower_extension(path),
                               path.string(), options);
}

TriangleMesh load_mesh_from_memory(std::string bytes, const std::string& format, const std::string& name, const MeshLoadOptions& options) {
  check_load_options(options);
  const std::filesystem::path path(name);
  if (bytes.empty()) throw InputError("mesh file " + quoted(path) + " is empty (0 bytes); re-export the mesh");

  const std::string ext = format;
  if (ext != "stl" && ext != "obj" && ext != "ply" && ext != "off")
    throw InputError(
        "cannot read " + quoted(path) + ": '" + (ext.empty() ? std::string("(no extension)") : "." + ext) +
        "' is not a mesh format nlgeo reads; supported formats are STL (ASCII or binary), OBJ, PLY and OFF: convert it to one of them");
  bytes = checked_mesh_bytes(std::move(bytes), ext, name);

  Assimp::Importer importer;
  // Deliberately no FindInvalidData / FindDegenerates / JoinIdenticalVertices (docs/design.md section 9):
  // they drop whole meshes or depend on file units. We validate and weld ourselves. The faces
  // are checked before assimp triangulates them: its triangulation reads past the vertices for
  // an index out of range and aborts on an empty face.
  const aiScene* scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), 0, ext.c_str());
  auto refuse_unreadable = [&] {
    std::string reason = importer.GetErrorString();
    if (reason.empty()) reason = "no mesh found";
    throw InputError("cannot read " + quoted(path) + " as a mesh (" + reason +
                     "); supported formats are STL (ASCII or binary), OBJ, PLY and OFF");
  };
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0 || scene->mRootNode == nullptr) refuse_unreadable();
  check_faces(path, *scene);
  scene = importer.ApplyPostProcessing(aiProcess_Triangulate);
  if (scene == nullptr || scene->mRootNode == nullptr) refuse_unreadable();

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
      throw InputError("mesh file " + quoted(path) +
                       " has a non-finite coordinate (NaN or infinity, or beyond single precision) at vertex " + std::to_string(v) +
                       "; fix or remove that vertex in the source model");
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
  if (format == nullptr) throw ParameterError("cannot save a mesh as '" + path.string() + "': use a .obj, .stl or .ply file name");
  AtomicFile file(path);  // assimp writes its temporary by path; renamed when complete
  // One assimp mesh per region (OBJ keeps them as named groups; no .mtl: regions are not
  // materials); the scene owns what it points to.
  aiScene scene;
  scene.mRootNode = new aiNode();
  scene.mMaterials = new aiMaterial* [1] { new aiMaterial() };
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
