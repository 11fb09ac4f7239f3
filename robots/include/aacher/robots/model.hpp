// The neutral robot model every physics plugin builds from: links, inertials, joints with limits, and
// visual/collision geometry as primitives or triangle meshes. Knows no physics engine.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace aacher::robots {

// A refused robot file: what() names the file and the element.
class LoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;           // metres, in the mesh's own frame (scale applied)
  std::vector<std::array<uint32_t, 3>> triangles;  // counter-clockwise seen from outside
};

struct Geometry {
  enum class Type { Box, Sphere, Cylinder, Mesh };
  Type type = Type::Box;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // in the link frame
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();         // Box: full extents x y z, metres
  double radius = 0;                                          // Sphere, Cylinder
  double length = 0;                                          // Cylinder, along its local z
  std::string mesh_file;                                      // Mesh: resolved absolute path
  std::shared_ptr<const TriangleMesh> mesh;                   // Mesh: loaded by assimp
  Eigen::Vector4d rgba{0.7, 0.7, 0.7, 1.0};                   // visual colour
};

struct Inertial {
  double mass = 0;                                           // kg, > 0 for every non-fixed-to-world link
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // centre of mass frame in the link frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();         // kg m^2 about the COM, in the origin frame
};

struct Link {
  std::string name;
  bool has_inertial = false;
  Inertial inertial;
  std::vector<Geometry> visuals;
  std::vector<Geometry> collisions;
  int parent_joint = -1;          // index into RobotModel::joints, -1 for the root
  std::vector<int> child_joints;  // indices into RobotModel::joints
};

struct Joint {
  enum class Type { Revolute, Continuous, Prismatic, Fixed };
  std::string name;
  Type type = Type::Fixed;
  int parent_link = -1;                                      // index into RobotModel::links
  int child_link = -1;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // child joint frame in the parent link frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();           // unit, in the joint frame
  bool has_limits = false;
  double lower = 0, upper = 0;  // rad or m
  double effort = 0;            // N m or N
  double velocity = 0;          // rad/s or m/s
  double damping = 0, friction = 0;
};

struct RobotModel {
  std::string name;
  std::string source_file;
  std::vector<Link> links;
  std::vector<Joint> joints;  // in topological order: a joint's parent link is the root or a child of an earlier joint
  int root_link = 0;

  int link_index(const std::string &name) const;   // -1 if absent
  int joint_index(const std::string &name) const;  // -1 if absent
  // The movable (non-fixed) joints in topological order.
  std::vector<int> movable_joints() const;
  // World pose of every link for joint positions q (one per movable joint, movable_joints() order), the root at
  // `base`.
  std::vector<Eigen::Isometry3d> link_poses(const std::vector<double> &q,
                                            const Eigen::Isometry3d &base = Eigen::Isometry3d::Identity()) const;
};

// Reads a URDF with urdfdom and its meshes (STL/OBJ/DAE, "package://" and relative paths resolved against the
// URDF's folder) with assimp. Throws LoadError naming the file and element for: unreadable or broken XML, a
// missing mesh, a joint naming no link, a non-positive mass or non-positive-definite inertia, a loop or more
// than one root.
RobotModel load_urdf(const std::string &path);

// Loads one mesh file (applying `scale`). Throws LoadError naming the file.
std::shared_ptr<const TriangleMesh> load_mesh(const std::string &path,
                                              const Eigen::Vector3d &scale = Eigen::Vector3d::Ones());

}  // namespace aacher::robots
