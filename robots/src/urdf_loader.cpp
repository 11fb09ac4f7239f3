// load_urdf: a URDF read with urdfdom and its meshes with assimp into a RobotModel, every element checked (mesh
// paths and refusals: robots/README.md).
#include <Eigen/Eigenvalues>
#include <cmath>
#include <console_bridge/console.h>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <queue>
#include <sstream>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include "aacher/robots/model.hpp"

namespace aacher::robots {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const std::string &file, const std::string &what) { throw LoadError(file + ": " + what); }

// urdfdom reports its reasons through console_bridge; collect them so the error names the element.
class CaptureHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string &text, console_bridge::LogLevel level, const char *, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!messages.empty()) messages += "; ";
      messages += text;
    }
  }
  std::string messages;
};

std::mutex &console_mutex() {
  static std::mutex m;
  return m;
}

Eigen::Isometry3d to_iso(const urdf::Pose &p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

fs::path resolve_mesh_path(const std::string &name, const fs::path &urdf_dir) {
  const std::string pkg_prefix = "package://", file_prefix = "file://";
  if (name.rfind(pkg_prefix, 0) == 0) {
    const std::string rest = name.substr(pkg_prefix.size());
    const size_t slash = rest.find('/');
    const std::string pkg = rest.substr(0, slash);
    const std::string inside = slash == std::string::npos ? std::string() : rest.substr(slash + 1);
    for (fs::path d = urdf_dir; !d.empty(); d = d.parent_path()) {
      if (d.filename() == pkg) return d / inside;
      if (d == d.parent_path()) break;
    }
    return urdf_dir / inside;
  }
  if (name.rfind(file_prefix, 0) == 0) return fs::path(name.substr(file_prefix.size()));
  const fs::path p(name);
  return p.is_absolute() ? p : urdf_dir / p;
}

Geometry convert_geometry(const urdf::Geometry &g, const urdf::Pose &origin, const std::string &file,
                          const std::string &where, const fs::path &urdf_dir) {
  Geometry out;
  out.origin = to_iso(origin);
  switch (g.type) {
    case urdf::Geometry::BOX: {
      const auto &b = static_cast<const urdf::Box &>(g);
      out.type = Geometry::Type::Box;
      out.box_size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
      if (!(out.box_size.minCoeff() > 0)) fail(file, where + ": <box size> must be positive");
      break;
    }
    case urdf::Geometry::SPHERE: {
      out.type = Geometry::Type::Sphere;
      out.radius = static_cast<const urdf::Sphere &>(g).radius;
      if (!(out.radius > 0)) fail(file, where + ": <sphere radius> must be positive");
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto &c = static_cast<const urdf::Cylinder &>(g);
      out.type = Geometry::Type::Cylinder;
      out.radius = c.radius;
      out.length = c.length;
      if (!(out.radius > 0 && out.length > 0)) fail(file, where + ": <cylinder> radius and length must be positive");
      break;
    }
    case urdf::Geometry::MESH: {
      const auto &m = static_cast<const urdf::Mesh &>(g);
      out.type = Geometry::Type::Mesh;
      const fs::path p = resolve_mesh_path(m.filename, urdf_dir);
      std::error_code ec;
      if (!fs::is_regular_file(p, ec))
        fail(file, where + ": mesh '" + m.filename + "' not found (looked for " + p.string() + ")");
      out.mesh_file = fs::absolute(p).lexically_normal().string();
      try {
        out.mesh = load_mesh(out.mesh_file, Eigen::Vector3d(m.scale.x, m.scale.y, m.scale.z));
      } catch (const LoadError &e) {
        fail(file, where + ": " + e.what());
      }
      break;
    }
  }
  return out;
}

// Positive definite and physically consistent (triangle inequality on the principal moments).
bool inertia_ok(const Eigen::Matrix3d &I) {
  if (!I.allFinite()) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  const Eigen::Vector3d e = es.eigenvalues();
  if (!(e.minCoeff() > 0)) return false;
  const double tol = 1e-9 * e.maxCoeff();
  return e[0] + e[1] + tol >= e[2] && e[0] + e[2] + tol >= e[1] && e[1] + e[2] + tol >= e[0];
}

// Refuses loops before urdfdom sees them: it would build a reference cycle (and leak it) or give a vague
// message. Broken XML is left to urdfdom, which says what is wrong.
void check_tree(const std::string &xml, const std::string &file) {
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  if (doc.Error()) return;
  const TiXmlElement *robot = doc.FirstChildElement("robot");
  if (!robot) return;
  std::map<std::string, std::pair<std::string, std::string>> parent_of;  // child -> (parent link, joint)
  for (const TiXmlElement *j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const char *name = j->Attribute("name");
    const TiXmlElement *p = j->FirstChildElement("parent"), *c = j->FirstChildElement("child");
    if (!name || !p || !c || !p->Attribute("link") || !c->Attribute("link")) continue;  // urdfdom reports these
    const std::string child = c->Attribute("link");
    auto [it, fresh] = parent_of.emplace(child, std::make_pair(std::string(p->Attribute("link")), std::string(name)));
    if (!fresh)
      fail(file, "<link name=\"" + child + "\"> is the child of two joints, <joint name=\"" + it->second.second +
                     "\"> and <joint name=\"" + name + "\">: the joints form a loop");
  }
  for (const auto &entry : parent_of) {
    std::string at = entry.first;
    for (size_t hops = 0; parent_of.count(at); ++hops) {
      at = parent_of.at(at).first;
      if (hops > parent_of.size())
        fail(file, "<joint name=\"" + entry.second.second + "\"> is part of a loop of joints (through <link name=\"" +
                       at + "\">)");
    }
  }
}

std::string read_text(const std::string &path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LoadError(path + ": cannot open the file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// urdfdom's model of the file, loops refused first; its reasons for refusing the file go into the error.
urdf::ModelInterfaceSharedPtr parse(const std::string &xml, const std::string &path) {
  check_tree(xml, path);
  std::lock_guard<std::mutex> lock(console_mutex());
  CaptureHandler capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr src = urdf::parseURDF(xml);
  console_bridge::restorePreviousOutputHandler();
  if (!src) fail(path, "not a valid URDF: " + (capture.messages.empty() ? "urdfdom refused it" : capture.messages));
  return src;
}

Inertial convert_inertial(const urdf::Inertial &in, const std::string &path, const std::string &where) {
  Inertial out;
  out.mass = in.mass;
  out.origin = to_iso(in.origin);
  out.inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  if (!(in.mass > 0) || !std::isfinite(in.mass))
    fail(path, where + " <inertial><mass value=\"" + std::to_string(in.mass) + "\"> must be positive");
  if (!inertia_ok(out.inertia))
    fail(path, where + " <inertial><inertia> is not positive definite or violates the triangle inequality");
  return out;
}

// A link's inertial, visuals (with their colours) and collision geometry; its joints are added by the walk.
Link convert_link(const urdf::Link &l, const std::string &path, const fs::path &urdf_dir) {
  Link link;
  link.name = l.name;
  const std::string where = "<link name=\"" + l.name + "\">";
  if (l.inertial) {
    link.has_inertial = true;
    link.inertial = convert_inertial(*l.inertial, path, where);
  }
  const auto &visuals = l.visual_array;
  for (size_t k = 0; k < visuals.size(); ++k) {
    if (!visuals[k]->geometry) fail(path, where + " <visual> has no geometry");
    Geometry g = convert_geometry(*visuals[k]->geometry, visuals[k]->origin, path,
                                  where + " <visual> " + std::to_string(k), urdf_dir);
    if (visuals[k]->material) {
      const urdf::Color &c = visuals[k]->material->color;
      g.rgba = Eigen::Vector4d(c.r, c.g, c.b, c.a);
    }
    link.visuals.push_back(std::move(g));
  }
  const auto &collisions = l.collision_array;
  for (size_t k = 0; k < collisions.size(); ++k) {
    if (!collisions[k]->geometry) fail(path, where + " <collision> has no geometry");
    link.collisions.push_back(convert_geometry(*collisions[k]->geometry, collisions[k]->origin, path,
                                               where + " <collision> " + std::to_string(k), urdf_dir));
  }
  return link;
}

// A joint's type, origin, axis, limits and dynamics; its parent and child links are set by the walk.
Joint convert_joint(const urdf::Joint &j, const std::string &path) {
  const std::string jw = "<joint name=\"" + j.name + "\">";
  Joint joint;
  joint.name = j.name;
  switch (j.type) {
    case urdf::Joint::REVOLUTE:
      joint.type = Joint::Type::Revolute;
      break;
    case urdf::Joint::CONTINUOUS:
      joint.type = Joint::Type::Continuous;
      break;
    case urdf::Joint::PRISMATIC:
      joint.type = Joint::Type::Prismatic;
      break;
    case urdf::Joint::FIXED:
      joint.type = Joint::Type::Fixed;
      break;
    default:
      fail(path, jw + ": type must be revolute, continuous, prismatic or fixed");
  }
  joint.origin = to_iso(j.parent_to_joint_origin_transform);
  const Eigen::Vector3d axis(j.axis.x, j.axis.y, j.axis.z);
  if (joint.type != Joint::Type::Fixed) {
    if (!(axis.norm() > 1e-9)) fail(path, jw + " <axis> must be non-zero");
    joint.axis = axis.normalized();
  }
  if (j.limits && joint.type != Joint::Type::Fixed) {
    joint.has_limits = joint.type != Joint::Type::Continuous;
    joint.lower = j.limits->lower;
    joint.upper = j.limits->upper;
    joint.effort = j.limits->effort;
    joint.velocity = j.limits->velocity;
    if (joint.has_limits && !(joint.lower <= joint.upper)) fail(path, jw + " <limit>: lower > upper");
  }
  if (j.dynamics) {
    joint.damping = j.dynamics->damping;
    joint.friction = j.dynamics->friction;
  }
  return joint;
}

// Walks the tree from the root breadth-first, so joints come out in topological order.
void walk_tree(const urdf::ModelInterface &src, const std::string &path, const fs::path &urdf_dir,
               RobotModel &model) {
  const urdf::LinkConstSharedPtr root = src.getRoot();
  if (!root) fail(path, "no root link");
  std::map<std::string, int> link_ids;
  std::queue<urdf::LinkConstSharedPtr> todo;
  todo.push(root);
  while (!todo.empty()) {
    const urdf::LinkConstSharedPtr l = todo.front();
    todo.pop();
    if (link_ids.count(l->name)) fail(path, "<link name=\"" + l->name + "\"> is reached twice: the joints form a loop");
    const int id = static_cast<int>(model.links.size());
    link_ids[l->name] = id;
    model.links.push_back(convert_link(*l, path, urdf_dir));
    for (const urdf::JointSharedPtr &j : l->child_joints) {
      Joint joint = convert_joint(*j, path);
      joint.parent_link = id;
      const urdf::LinkConstSharedPtr child = src.getLink(j->child_link_name);
      if (!child) fail(path, "<joint name=\"" + j->name + "\">: child link '" + j->child_link_name + "' does not exist");
      // Child ids are assigned in BFS order: its id is the current count plus the queue length.
      joint.child_link = static_cast<int>(model.links.size() + todo.size());
      model.links[id].child_joints.push_back(static_cast<int>(model.joints.size()));
      model.joints.push_back(std::move(joint));
      todo.push(child);
    }
  }
  for (size_t j = 0; j < model.joints.size(); ++j)
    model.links[model.joints[j].child_link].parent_joint = static_cast<int>(j);
  if (model.links.size() != src.links_.size())
    fail(path, "some links are not connected to the root link '" + root->name + "'");
}

// What the walk cannot see link by link: every moved link has mass, and the joints are in topological order.
void check_model(const RobotModel &model, const std::string &path) {
  // A link moved by a joint needs mass; massless links are fine only when welded (fixed) to something.
  for (const Joint &j : model.joints) {
    const Link &c = model.links[j.child_link];
    if (j.type != Joint::Type::Fixed && !c.has_inertial)
      fail(path, "<link name=\"" + c.name + "\"> is moved by <joint name=\"" + j.name + "\"> but has no <inertial>");
  }
  // Joints are in BFS order, which is topological: check the invariant the header promises.
  for (size_t j = 0; j < model.joints.size(); ++j) {
    const int p = model.joints[j].parent_link;
    if (p != model.root_link && model.links[p].parent_joint >= static_cast<int>(j)) fail(path, "internal: joint order");
  }
}

}  // namespace

RobotModel load_urdf(const std::string &path) {
  const urdf::ModelInterfaceSharedPtr src = parse(read_text(path), path);
  RobotModel model;
  model.name = src->getName();
  model.source_file = fs::absolute(path).lexically_normal().string();
  walk_tree(*src, path, fs::absolute(fs::path(path)).parent_path(), model);
  check_model(model, path);
  return model;
}

}  // namespace aacher::robots
