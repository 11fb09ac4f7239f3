// load_mesh: one mesh file (STL, OBJ, DAE) read with assimp into a TriangleMesh.
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>

#include "aacher/robots/model.hpp"

namespace aacher::robots {

std::shared_ptr<const TriangleMesh> load_mesh(const std::string &path, const Eigen::Vector3d &scale) {
  Assimp::Importer importer;
  // PreTransformVertices bakes node transforms (and COLLADA units) into the vertices: one flat mesh.
  const aiScene *scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                                     aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE))
    throw LoadError(path + ": cannot read mesh: " + importer.GetErrorString());
  auto mesh = std::make_shared<TriangleMesh>();
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh *am = scene->mMeshes[m];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    const auto base = static_cast<uint32_t>(mesh->vertices.size());
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D &p = am->mVertices[v];
      mesh->vertices.emplace_back(static_cast<float>(p.x * scale.x()), static_cast<float>(p.y * scale.y()),
                                  static_cast<float>(p.z * scale.z()));
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace &face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh->triangles.push_back({base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  if (mesh->triangles.empty()) throw LoadError(path + ": mesh has no triangles");
  return mesh;
}

}  // namespace aacher::robots
