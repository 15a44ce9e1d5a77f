// Link shapes read from URDF for drawing: each primitive kind, origins with rpy, materials
// inline and by name, collision shapes as the fallback, meshes and unknown geometries
// skipped with a reason, and the errors for values no shape can have.
#include "server/io/urdf_model.hpp"
#include "sim/core/error.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <string>

namespace amsim::io {
namespace {

using Kind = VehicleShape::Kind;

std::string modelPath(const std::string& name) { return std::string(AMSIM_MODELS_DIR) + "/" + name; }

std::string robot(const std::string& body) { return "<?xml version='1.0'?>\n<robot name='shapes'>\n" + body + "</robot>\n"; }

std::string visual(const std::string& geometry, const std::string& extra = "") {
  return "<visual>" + extra + "<geometry>" + geometry + "</geometry></visual>";
}

// URDF's rpy: fixed axes x, y, z in that order, R = Rz(yaw) Ry(pitch) Rx(roll).
Mat3 rpy(double r, double p, double y) {
  return (Eigen::AngleAxisd(y, Vec3::UnitZ()) * Eigen::AngleAxisd(p, Vec3::UnitY()) *
          Eigen::AngleAxisd(r, Vec3::UnitX()))
      .toRotationMatrix();
}

std::string fileText(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  std::string text;
  char buffer[4096];
  for (std::size_t n; f && (n = std::fread(buffer, 1, sizeof buffer, f)) > 0;) text.append(buffer, n);
  if (f) std::fclose(f);
  return text;
}

void expectRejected(const std::string& text, std::initializer_list<std::string> parts) {
  testing::internal::CaptureStderr();
  try {
    shapesFromUrdf(text, "bad.urdf");
    testing::internal::GetCapturedStderr();
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const Error& e) {
    EXPECT_EQ(testing::internal::GetCapturedStderr(), "") << "urdfdom printed to stderr";
    EXPECT_EQ(e.code(), "invalid_urdf");
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("bad.urdf: ", 0), 0u) << message;
    for (const std::string& p : parts) EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
  }
}

TEST(UrdfShapes, ReadsABox) {
  const UrdfShapes s = shapesFromUrdf(robot("<link name='a'>" + visual("<box size='0.1 0.2 0.3'/>") + "</link>"), "t.urdf");
  ASSERT_EQ(s.shapes.size(), 1u);
  EXPECT_EQ(s.shapes[0].link, "a");
  EXPECT_EQ(s.shapes[0].kind, Kind::kBox);
  EXPECT_EQ(s.shapes[0].size, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(s.shapes[0].translation, Vec3::Zero());
  EXPECT_EQ(s.shapes[0].rotation, Mat3::Identity());
  EXPECT_FALSE(s.shapes[0].has_color);
  EXPECT_TRUE(s.skipped.empty());
}

TEST(UrdfShapes, ReadsACylinderAndASphere) {
  const UrdfShapes s = shapesFromUrdf(
      robot("<link name='a'>" + visual("<cylinder radius='0.02' length='0.5'/>") + visual("<sphere radius='0.07'/>") +
            "</link>"),
      "t.urdf");
  ASSERT_EQ(s.shapes.size(), 2u);
  EXPECT_EQ(s.shapes[0].kind, Kind::kCylinder);
  EXPECT_EQ(s.shapes[0].radius, 0.02);
  EXPECT_EQ(s.shapes[0].length, 0.5);
  EXPECT_EQ(s.shapes[1].kind, Kind::kSphere);
  EXPECT_EQ(s.shapes[1].radius, 0.07);
}

TEST(UrdfShapes, TheOriginsXyzAndRpyAreTheShapesPoseInItsLink) {
  const UrdfShapes s = shapesFromUrdf(
      robot("<link name='a'>" + visual("<sphere radius='1'/>", "<origin xyz='0.1 -0.2 0.3' rpy='0.4 -0.5 0.6'/>") +
            "</link>"),
      "t.urdf");
  ASSERT_EQ(s.shapes.size(), 1u);
  EXPECT_LT((s.shapes[0].translation - Vec3(0.1, -0.2, 0.3)).norm(), 1e-15);
  EXPECT_LT((s.shapes[0].rotation - rpy(0.4, -0.5, 0.6)).norm(), 1e-15);
}

TEST(UrdfShapes, MaterialsInlineAndByTheRobotsName) {
  const UrdfShapes s = shapesFromUrdf(
      robot("<material name='orange'><color rgba='1 0.5 0 1'/></material>\n"
            "<material name='wood'><texture filename='wood.png'/></material>\n"
            "<link name='a'>" +
            visual("<box size='1 1 1'/>", "<material name='orange'/>") +
            visual("<box size='1 1 1'/>", "<material name='glass'><color rgba='0.2 0.4 0.6 0.25'/></material>") +
            visual("<box size='1 1 1'/>", "<material name='wood'/>") + visual("<box size='1 1 1'/>") + "</link>"),
      "t.urdf");
  ASSERT_EQ(s.shapes.size(), 4u);
  EXPECT_TRUE(s.shapes[0].has_color);
  EXPECT_EQ(s.shapes[0].rgba, (std::array<double, 4>{1.0, 0.5, 0.0, 1.0}));
  EXPECT_TRUE(s.shapes[1].has_color);
  // urdfdom stores colours as float.
  EXPECT_EQ(s.shapes[1].rgba, (std::array<double, 4>{0.2f, 0.4f, 0.6f, 0.25f}));
  EXPECT_FALSE(s.shapes[2].has_color) << "a texture is not a colour";
  EXPECT_FALSE(s.shapes[3].has_color);
}

TEST(UrdfShapes, MeshesAndUnknownGeometriesAreSkippedWithTheLinkAndWhy) {
  const UrdfShapes s = shapesFromUrdf(
      robot("<link name='a'>" + visual("<mesh filename='package://arm/base.stl'/>") + visual("<box size='1 1 1'/>") +
            visual("<capsule radius='0.1' length='0.3'/>") + "</link>"),
      "t.urdf");
  ASSERT_EQ(s.shapes.size(), 1u);
  EXPECT_EQ(s.shapes[0].kind, Kind::kBox);
  ASSERT_EQ(s.skipped.size(), 2u);
  for (const SkippedShape& k : s.skipped) EXPECT_EQ(k.link, "a");
  std::string reasons = s.skipped[0].reason + " | " + s.skipped[1].reason;
  EXPECT_NE(reasons.find("mesh shapes are not drawn (package://arm/base.stl)"), std::string::npos) << reasons;
  EXPECT_NE(reasons.find("'capsule' shapes are not drawn"), std::string::npos) << reasons;
}

// A link with no drawable visual (none, or only meshes) is drawn by its collision shapes; a
// link that has one is not (its collisions are usually the same shape, coarser).
TEST(UrdfShapes, CollisionShapesDrawALinkWithoutAVisual) {
  const std::string collision = "<collision><origin xyz='0 0 1'/><geometry><cylinder radius='0.1' length='2'/></geometry></collision>";
  const UrdfShapes s = shapesFromUrdf(
      robot("<link name='plain'>" + collision + "</link>\n<link name='meshed'>" +
            visual("<mesh filename='m.dae'/>") + collision + "</link>\n<link name='drawn'>" +
            visual("<sphere radius='0.5'/>") + collision + "</link>\n" +
            "<joint name='j1' type='fixed'><parent link='plain'/><child link='meshed'/></joint>"
            "<joint name='j2' type='fixed'><parent link='plain'/><child link='drawn'/></joint>"),
      "t.urdf");
  ASSERT_EQ(s.shapes.size(), 3u);
  EXPECT_EQ(s.shapes[0].link, "plain");
  EXPECT_EQ(s.shapes[0].kind, Kind::kCylinder);
  EXPECT_EQ(s.shapes[0].translation, Vec3(0, 0, 1));
  EXPECT_EQ(s.shapes[1].link, "meshed");
  EXPECT_EQ(s.shapes[1].kind, Kind::kCylinder);
  EXPECT_EQ(s.shapes[2].link, "drawn");
  EXPECT_EQ(s.shapes[2].kind, Kind::kSphere);
  ASSERT_EQ(s.skipped.size(), 1u);
  EXPECT_EQ(s.skipped[0].link, "meshed");
}

TEST(UrdfShapes, ShapesFollowTheFilesLinkOrder) {
  const UrdfShapes s = shapesFromUrdf(
      robot("<link name='zeta'>" + visual("<sphere radius='1'/>") + "</link><link name='alpha'>" +
            visual("<sphere radius='2'/>") + "</link><joint name='j' type='fixed'><parent link='zeta'/><child link='alpha'/></joint>"),
      "t.urdf");
  ASSERT_EQ(s.shapes.size(), 2u);
  EXPECT_EQ(s.shapes[0].link, "zeta");
  EXPECT_EQ(s.shapes[1].link, "alpha");
}

TEST(UrdfShapes, TheShippedModels) {
  const UrdfShapes paper = shapesFromUrdf(fileText(modelPath("paper.urdf")), "paper.urdf");
  ASSERT_EQ(paper.shapes.size(), 3u);
  EXPECT_EQ(paper.shapes[0].size, Vec3(0.45, 0.45, 0.08));
  EXPECT_EQ(paper.shapes[2].link, "link2");
  EXPECT_EQ(paper.shapes[2].translation, Vec3(0, 0, -0.0075));
  const UrdfShapes arm3 = shapesFromUrdf(fileText(modelPath("arm3_pyp.urdf")), "arm3_pyp.urdf");
  ASSERT_EQ(arm3.shapes.size(), 5u);
  EXPECT_EQ(arm3.shapes[4].link, "gripper");
  EXPECT_LT((arm3.shapes[1].rotation - rpy(0, M_PI / 2, 0)).norm(), 1e-15);
}

TEST(UrdfShapes, RejectsANegativeBoxSize) {
  expectRejected(robot("<link name='a'>" + visual("<box size='0.1 -0.2 0.3'/>") + "</link>"),
                 {"<link name='a'>", "<visual>", "box size='-0.2'", "finite and positive"});
}

TEST(UrdfShapes, RejectsAZeroRadius) {
  expectRejected(robot("<link name='a'><collision><geometry><sphere radius='0'/></geometry></collision></link>"),
                 {"<link name='a'>", "<collision>", "sphere radius='0'"});
}

TEST(UrdfShapes, RejectsAColourOutsideZeroToOne) {
  expectRejected(robot("<link name='a'>" + visual("<box size='1 1 1'/>", "<material name='hot'><color rgba='2 0 0 1'/></material>") +
                       "</link>"),
                 {"malformed element", "Material [hot]", "color"});
}

TEST(UrdfShapes, RejectsAMalformedShape) {
  expectRejected(robot("<link name='a'>" + visual("<cylinder radius='0.1'/>") + "</link>"),
                 {"malformed element", "Cylinder"});
}

TEST(UrdfShapes, RejectsAMalformedFile) { expectRejected("<robot name='x'><link name='a'>", {"not well-formed XML"}); }

}  // namespace
}  // namespace amsim::io
