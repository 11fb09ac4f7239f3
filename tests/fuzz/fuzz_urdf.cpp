// libFuzzer target: the robot loader (robots/src/urdf_loader.cpp). The input is a URDF, or, when its first byte
// is 'M' or 'S', an OBJ or STL mesh (the rest of the input) for load_mesh. The URDF is written into a folder
// that also holds a small OBJ and STL mesh, so fuzzed files can reference them ("cube.obj", "cube.stl",
// "package://fuzz/cube.obj"). Every refusal must be a LoadError; an accepted robot must be finite everywhere
// (poses at q = 0, axes, limits, inertials, mesh vertices), the tree must be consistent, and an accepted mesh
// finite with indices in range. Anything else is a finding.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "aacher/robots/model.hpp"

namespace {

using namespace aacher::robots;

const std::string &folder() {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/aacher_fuzz_urdf_XXXXXX";
    if (!::mkdtemp(tmpl)) std::abort();
    const std::string d = std::string(tmpl) + "/fuzz";  // the package name of package://fuzz/...
    if (::mkdir(d.c_str(), 0700) != 0) std::abort();
    return d;
  }();
  return dir;
}

void write(const std::string &path, const uint8_t *data, size_t size) {
  std::FILE *f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
}
void write(const std::string &path, const std::string &text) {
  write(path, reinterpret_cast<const uint8_t *>(text.data()), text.size());
}

void require(bool ok, const char *what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_urdf: accepted input breaks the model's promise: %s\n", what);
    std::abort();
  }
}

bool finite(const Eigen::Isometry3d &t) { return t.matrix().allFinite(); }

void check_mesh(const TriangleMesh &m) {
  require(!m.triangles.empty(), "a mesh has no triangles");
  for (const auto &v : m.vertices) require(v.allFinite(), "a mesh vertex is not finite");
  for (const auto &t : m.triangles)
    for (uint32_t i : t) require(i < m.vertices.size(), "a triangle index is out of range");
}

void check_geometry(const Geometry &g) {
  require(finite(g.origin), "a geometry origin is not finite");
  require(g.box_size.allFinite() && std::isfinite(g.radius) && std::isfinite(g.length) && g.rgba.allFinite(),
          "a geometry size or colour is not finite");
  if (g.type == Geometry::Type::Mesh) {
    require(g.mesh != nullptr, "a mesh geometry without its mesh");
    check_mesh(*g.mesh);
  }
}

void check_model(const RobotModel &m) {
  require(!m.links.empty(), "no links");
  for (const Link &l : m.links) {
    if (l.has_inertial) {
      require(std::isfinite(l.inertial.mass) && l.inertial.mass > 0, "a mass is not positive and finite");
      require(finite(l.inertial.origin) && l.inertial.inertia.allFinite(), "an inertial is not finite");
    }
    for (const Geometry &g : l.visuals) check_geometry(g);
    for (const Geometry &g : l.collisions) check_geometry(g);
  }
  for (size_t j = 0; j < m.joints.size(); ++j) {
    const Joint &jt = m.joints[j];
    require(jt.parent_link >= 0 && jt.parent_link < int(m.links.size()) && jt.child_link >= 0 &&
                jt.child_link < int(m.links.size()) && m.links[jt.child_link].parent_joint == int(j),
            "a joint's links are inconsistent");
    require(finite(jt.origin) && jt.axis.allFinite(), "a joint origin or axis is not finite");
    require(std::isfinite(jt.lower) && std::isfinite(jt.upper) && std::isfinite(jt.effort) &&
                std::isfinite(jt.velocity) && std::isfinite(jt.damping) && std::isfinite(jt.friction),
            "a joint limit or dynamics value is not finite");
  }
  const std::vector<double> q(m.movable_joints().size(), 0.0);
  for (const Eigen::Isometry3d &p : m.link_poses(q)) require(finite(p), "a link pose at q = 0 is not finite");
}

const char *const kCubeObj =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
const char *const kTriangleStl =
    "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
    "endsolid t\n";

}  // namespace

extern "C" int LLVMFuzzerInitialize(int *, char ***) {
  write(folder() + "/cube.obj", kCubeObj);
  write(folder() + "/cube.stl", kTriangleStl);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size > 256 * 1024) return -1;
  if (size >= 1 && (data[0] == 'M' || data[0] == 'S')) {
    const std::string path = folder() + (data[0] == 'M' ? "/input.obj" : "/input.stl");
    write(path, data + 1, size - 1);
    try {
      check_mesh(*load_mesh(path, Eigen::Vector3d(1, 2, 3)));
    } catch (const LoadError &) {
    }
    return 0;
  }
  const std::string path = folder() + "/input.urdf";
  write(path, data, size);
  try {
    check_model(load_urdf(path));
  } catch (const LoadError &) {
  }
  return 0;
}
