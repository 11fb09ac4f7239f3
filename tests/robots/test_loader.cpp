// The URDF/mesh loader on good and broken files, written into a temp folder by each test.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "aacher/robots/model.hpp"

namespace fs = std::filesystem;
using aacher::robots::Geometry;
using aacher::robots::Joint;
using aacher::robots::load_mesh;
using aacher::robots::load_urdf;
using aacher::robots::LoadError;

namespace {

class Loader : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() / ("aacher_robots_" + std::to_string(rd()) + "_" + std::to_string(rd()));
    fs::create_directories(dir_ / "meshes");
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string &name, const std::string &text) {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  // A unit cube (edge 1, centred) as ASCII STL: 12 triangles.
  std::string write_cube_stl(const std::string &name) {
    const float v[8][3] = {{-.5f, -.5f, -.5f}, {.5f, -.5f, -.5f}, {.5f, .5f, -.5f}, {-.5f, .5f, -.5f},
                           {-.5f, -.5f, .5f},  {.5f, -.5f, .5f},  {.5f, .5f, .5f},  {-.5f, .5f, .5f}};
    const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                          {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
    std::string s = "solid cube\n";
    for (const auto &t : f) {
      s += " facet normal 0 0 0\n  outer loop\n";
      for (int k = 0; k < 3; ++k)
        s += "   vertex " + std::to_string(v[t[k]][0]) + " " + std::to_string(v[t[k]][1]) + " " +
             std::to_string(v[t[k]][2]) + "\n";
      s += "  endloop\n endfacet\n";
    }
    s += "endsolid cube\n";
    return write(name, s);
  }
  std::string write_tetra_obj(const std::string &name) {
    return write(name, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  }
  fs::path dir_;
};

const char *kInertial =
    "<inertial><origin xyz=\"0 0 0.1\"/><mass value=\"1.5\"/>"
    "<inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"0.015\"/></inertial>";

std::string xlink(const std::string &name, const std::string &body = kInertial) {
  return "<link name=\"" + name + "\">" + body + "</link>\n";
}
std::string xjoint(const std::string &name, const std::string &type, const std::string &parent,
                   const std::string &child, const std::string &extra = "") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" + child +
         "\"/>" + extra + "</joint>\n";
}
std::string robot(const std::string &body) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n" + body + "</robot>\n";
}

// Expects load_urdf(path) to throw a LoadError whose message contains the file name and every `parts`.
void expect_refused(const std::string &path, std::initializer_list<const char *> parts) {
  try {
    load_urdf(path);
    FAIL() << "accepted " << path;
  } catch (const LoadError &e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    for (const char *p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "missing '" << p << "' in: " << msg;
  }
}

}  // namespace

TEST_F(Loader, GoodChainWithPrimitivesAndMeshes) {
  write_cube_stl("meshes/cube.stl");
  write_tetra_obj("meshes/tetra.obj");
  const std::string visual_mesh =
      "<visual><origin xyz=\"0 0 0.2\"/><geometry><mesh filename=\"package://mybot/meshes/cube.stl\" scale=\"0.1 0.2 "
      "0.3\"/></geometry><material name=\"red\"><color rgba=\"1 0 0 1\"/></material></visual>"
      "<collision><geometry><box size=\"0.1 0.2 0.3\"/></geometry></collision>";
  const std::string p =
      write("mybot.urdf",
            robot(xlink("base", "") + xlink("l1", std::string(kInertial) + visual_mesh) +
                  xlink("l2", std::string(kInertial) +
                                  "<collision><geometry><mesh filename=\"meshes/tetra.obj\"/></geometry></collision>"
                                  "<visual><geometry><cylinder radius=\"0.05\" length=\"0.4\"/></geometry></visual>") +
                  xlink("tool", "") +
                  xjoint("j1", "revolute", "base", "l1",
                         "<origin xyz=\"0 0 0.5\" rpy=\"0 0 0\"/><axis xyz=\"0 0 2\"/>"
                         "<limit lower=\"-1\" upper=\"1\" effort=\"30\" velocity=\"2\"/><dynamics damping=\"0.5\"/>") +
                  xjoint("j2", "prismatic", "l1", "l2",
                         "<origin xyz=\"1 0 0\"/><axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"0.3\" effort=\"10\" "
                         "velocity=\"1\"/>") +
                  xjoint("jt", "fixed", "l2", "tool", "<origin xyz=\"0.1 0 0\"/>")));
  const auto m = load_urdf(p);
  EXPECT_EQ(m.name, "r");
  ASSERT_EQ(m.links.size(), 4u);
  ASSERT_EQ(m.joints.size(), 3u);
  EXPECT_EQ(m.links[m.root_link].name, "base");
  EXPECT_FALSE(m.links[m.root_link].has_inertial);
  const int l1 = m.link_index("l1"), l2 = m.link_index("l2");
  ASSERT_GE(l1, 0);
  EXPECT_EQ(m.link_index("nope"), -1);
  EXPECT_DOUBLE_EQ(m.links[l1].inertial.mass, 1.5);
  EXPECT_DOUBLE_EQ(m.links[l1].inertial.inertia(1, 1), 0.02);
  EXPECT_DOUBLE_EQ(m.links[l1].inertial.origin.translation().z(), 0.1);
  // The mesh: a unit cube scaled by 0.1 0.2 0.3, "package://mybot/" resolved to the URDF's folder (named
  // differently from the package: falls back to the URDF folder).
  ASSERT_EQ(m.links[l1].visuals.size(), 1u);
  const Geometry &g = m.links[l1].visuals[0];
  ASSERT_EQ(g.type, Geometry::Type::Mesh);
  ASSERT_TRUE(g.mesh);
  EXPECT_EQ(g.mesh->triangles.size(), 12u);
  EXPECT_EQ(g.mesh->vertices.size(), 8u);
  float maxz = 0;
  for (const auto &v : g.mesh->vertices) maxz = std::max(maxz, v.z());
  EXPECT_NEAR(maxz, 0.15f, 1e-6);
  EXPECT_EQ(fs::path(g.mesh_file), (dir_ / "meshes/cube.stl").lexically_normal());
  EXPECT_DOUBLE_EQ(g.rgba[0], 1.0);
  EXPECT_DOUBLE_EQ(g.rgba[1], 0.0);
  EXPECT_NEAR(g.origin.translation().z(), 0.2, 1e-12);
  ASSERT_EQ(m.links[l1].collisions.size(), 1u);
  EXPECT_EQ(m.links[l1].collisions[0].type, Geometry::Type::Box);
  EXPECT_DOUBLE_EQ(m.links[l1].collisions[0].box_size.y(), 0.2);
  ASSERT_EQ(m.links[l2].collisions.size(), 1u);
  EXPECT_EQ(m.links[l2].collisions[0].mesh->triangles.size(), 4u);
  EXPECT_EQ(m.links[l2].visuals[0].type, Geometry::Type::Cylinder);
  EXPECT_DOUBLE_EQ(m.links[l2].visuals[0].length, 0.4);
  // Joints: topological order, axis normalised, limits and dynamics.
  const Joint &j1 = m.joints[m.joint_index("j1")];
  EXPECT_EQ(j1.type, Joint::Type::Revolute);
  EXPECT_TRUE(j1.axis.isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(j1.has_limits);
  EXPECT_DOUBLE_EQ(j1.lower, -1);
  EXPECT_DOUBLE_EQ(j1.effort, 30);
  EXPECT_DOUBLE_EQ(j1.damping, 0.5);
  EXPECT_EQ(m.joints[m.joint_index("j2")].type, Joint::Type::Prismatic);
  for (size_t j = 0; j < m.joints.size(); ++j) {
    const int p = m.joints[j].parent_link;
    EXPECT_TRUE(p == m.root_link || m.links[p].parent_joint < static_cast<int>(j));
    EXPECT_EQ(m.links[m.joints[j].child_link].parent_joint, static_cast<int>(j));
  }
  EXPECT_EQ(m.movable_joints().size(), 2u);
  // Forward kinematics: j1 turns the chain by 90 degrees about z, j2 slides 0.2 along l1's x.
  const auto poses = m.link_poses({M_PI / 2, 0.2});
  const Eigen::Vector3d tool = poses[m.link_index("tool")].translation();
  EXPECT_TRUE(tool.isApprox(Eigen::Vector3d(0, 1.3, 0.5), 1e-9)) << tool.transpose();
  EXPECT_THROW(m.link_poses({0.0}), std::invalid_argument);
}

TEST_F(Loader, PackageUriFindsNamedAncestor) {
  write_tetra_obj("mypkg/meshes/t.obj");
  const std::string p = write(
      "mypkg/urdf/r.urdf",
      robot(xlink("base", "<visual><geometry><mesh filename=\"package://mypkg/meshes/t.obj\"/></geometry></visual>")));
  const auto m = load_urdf(p);
  EXPECT_EQ(fs::path(m.links[0].visuals[0].mesh_file), (dir_ / "mypkg/meshes/t.obj").lexically_normal());
}

TEST_F(Loader, RefusesMissingFile) {
  const std::string p = (dir_ / "absent.urdf").string();
  expect_refused(p, {"cannot open"});
}

TEST_F(Loader, RefusesBrokenXml) {
  const std::string p = write("broken.urdf", "<robot name=\"r\"><link name=\"a\"></robot");
  expect_refused(p, {"not a valid URDF"});
}

TEST_F(Loader, RefusesMissingMesh) {
  const std::string p = write(
      "m.urdf", robot(xlink("base", "<visual><geometry><mesh filename=\"meshes/none.stl\"/></geometry></visual>")));
  expect_refused(p, {"<link name=\"base\">", "<visual>", "none.stl", "not found"});
}

TEST_F(Loader, RefusesUnreadableMesh) {
  write("meshes/junk.stl", "this is not a mesh");
  const std::string p =
      write("m.urdf",
            robot(xlink("base", "<collision><geometry><mesh filename=\"meshes/junk.stl\"/></geometry></collision>")));
  expect_refused(p, {"<link name=\"base\">", "<collision>", "junk.stl"});
}

TEST_F(Loader, RefusesJointNamingNoLink) {
  const std::string p = write("j.urdf", robot(xlink("base") + xlink("a") + xjoint("j_bad", "fixed", "base", "ghost")));
  expect_refused(p, {"ghost"});
}

TEST_F(Loader, RefusesNonPositiveMass) {
  const std::string bad_mass =
      "<inertial><mass value=\"0\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>";
  const std::string p = write("mass.urdf", robot(xlink("base") + xlink("arm", bad_mass) +
                                                 xjoint("j", "continuous", "base", "arm", "<axis xyz=\"0 0 1\"/>")));
  expect_refused(p, {"<link name=\"arm\">", "mass"});
  const std::string neg = "<inertial><mass value=\"-2\"/><inertia ixx=\"1\" iyy=\"1\" izz=\"1\"/></inertial>";
  expect_refused(write("neg.urdf", robot(xlink("base", neg))), {"<link name=\"base\">", "mass"});
}

TEST_F(Loader, RefusesBadInertia) {
  const std::string bad =
      "<inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"-1\" iyz=\"0\" izz=\"1\"/></inertial>";
  expect_refused(write("i.urdf", robot(xlink("base", bad))), {"<link name=\"base\">", "<inertia>"});
  const std::string tri = "<inertial><mass value=\"1\"/><inertia ixx=\"1\" iyy=\"1\" izz=\"3\"/></inertial>";
  expect_refused(write("t.urdf", robot(xlink("base", tri))), {"<link name=\"base\">", "triangle"});
}

TEST_F(Loader, RefusesMovedLinkWithoutInertial) {
  const std::string p = write("n.urdf", robot(xlink("base") + xlink("arm", "") +
                                              xjoint("j", "revolute", "base", "arm",
                                                     "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>")));
  expect_refused(p, {"<link name=\"arm\">", "<joint name=\"j\">", "no <inertial>"});
}

TEST_F(Loader, RefusesLoop) {
  // a -> b -> c -> a: every link has a parent, so there is no root, or c gets two parents.
  const std::string p =
      write("loop.urdf", robot(xlink("base") + xlink("a") + xlink("b") + xjoint("j0", "fixed", "base", "a") +
                               xjoint("j1", "fixed", "a", "b") + xjoint("j2", "fixed", "b", "a")));
  try {
    load_urdf(p);
    FAIL() << "loop accepted";
  } catch (const LoadError &e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(p), std::string::npos) << msg;
    EXPECT_TRUE(msg.find("\"a\"") != std::string::npos || msg.find("[a]") != std::string::npos ||
                msg.find("loop") != std::string::npos || msg.find("root") != std::string::npos)
        << msg;
  }
  const std::string cyc = write(
      "cycle.urdf", robot(xlink("a") + xlink("b") + xjoint("j1", "fixed", "a", "b") + xjoint("j2", "fixed", "b", "a")));
  expect_refused(cyc, {});
}

TEST_F(Loader, RefusesTwoRoots) {
  const std::string p =
      write("roots.urdf", robot(xlink("base") + xlink("other") + xlink("a") + xjoint("j", "fixed", "base", "a")));
  expect_refused(p, {"root"});
}

TEST_F(Loader, LoadMeshRefusesMissingFile) {
  const std::string p = (dir_ / "meshes/none.obj").string();
  try {
    load_mesh(p);
    FAIL();
  } catch (const LoadError &e) {
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(FetchDescription, LoadsAsSevenDofArmWithGripper) {
  const std::string path = std::string(AACHER_ROBOTS_DIR) + "/fetch/fetch.urdf";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path << " yet";
  const auto m = load_urdf(path);
  int revolute = 0, prismatic = 0;
  for (int j : m.movable_joints()) {
    revolute += m.joints[j].type == Joint::Type::Revolute || m.joints[j].type == Joint::Type::Continuous;
    prismatic += m.joints[j].type == Joint::Type::Prismatic;
  }
  EXPECT_EQ(revolute, 7);
  EXPECT_EQ(prismatic, 2);
  EXPECT_GE(m.link_index("gripper_link"), 0);
  for (const auto &l : m.links)
    for (const auto &g : l.collisions)
      if (g.type == Geometry::Type::Mesh) {
        EXPECT_LE(g.mesh->triangles.size(), 500u) << l.name << ": collision mesh too fine";
      }
}
