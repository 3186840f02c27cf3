// URDF loader: TinyXML (the parser liburdfdom uses) checks the document and keeps the line of
// every element for messages; liburdfdom builds the model; assimp reads collision meshes.
#include "proxguard/model/urdf.hpp"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <console_bridge/console.h>
#include <tinyxml.h>

#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>

#include "proxguard/config/yaml_reader.hpp"
#include "proxguard/core/error.hpp"
#include "robot_yaml.hpp"

namespace proxguard {

namespace fs = std::filesystem;

// -------------------------------------------------------------------------------------------
// Capsule fitting and meshes

FittedCapsule fit_capsule(const std::vector<Vec3>& points) {
  FittedCapsule c;
  if (points.empty()) return c;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Mat3 cov = Mat3::Zero();
  for (const Vec3& p : points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
  Vec3 axis = eig.eigenvectors().col(2);  // eigenvalues ascend: the last is the principal axis
  if (!(axis.norm() > 0.5)) axis = Vec3::UnitZ();
  axis.normalize();
  double r2 = 0.0;
  for (const Vec3& p : points) {
    const Vec3 d = p - mean;
    r2 = std::max(r2, (d - d.dot(axis) * axis).squaredNorm());
  }
  // Pull the ends in: a point at t (along the axis) and radial distance rho stays inside while
  // the nearer end is within sqrt(r^2 - rho^2) of t.
  double a = HUGE_VAL;
  double b = -HUGE_VAL;
  for (const Vec3& p : points) {
    const Vec3 d = p - mean;
    const double t = d.dot(axis);
    const double s = std::sqrt(std::max(0.0, r2 - (d - t * axis).squaredNorm()));
    a = std::min(a, t + s);
    b = std::max(b, t - s);
  }
  if (a > b) a = b = 0.5 * (a + b);  // any point of [b, a] covers every point
  c.from_m = mean + a * axis;
  c.to_m = mean + b * axis;
  double radius = std::sqrt(r2);
  // Check: every point within the radius of the segment (grow by the rounding found).
  const Vec3 seg = c.to_m - c.from_m;
  const double len2 = seg.squaredNorm();
  for (const Vec3& p : points) {
    const double u = len2 > 0.0 ? std::clamp((p - c.from_m).dot(seg) / len2, 0.0, 1.0) : 0.0;
    radius = std::max(radius, (p - (c.from_m + u * seg)).norm());
  }
  c.radius_m = radius;
  return c;
}

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return s;
}

bool supported_mesh(const fs::path& p) {
  const std::string ext = lower(p.extension().string());
  return ext == ".stl" || ext == ".obj" || ext == ".dae";
}

void collect_vertices(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                      std::vector<Vec3>& out) {
  const aiMatrix4x4 t = parent * node.mTransformation;
  for (unsigned i = 0; i < node.mNumMeshes; ++i) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[i]];
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D p = t * mesh.mVertices[v];
      out.emplace_back(p.x, p.y, p.z);
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) collect_vertices(scene, *node.mChildren[c], t, out);
}

}  // namespace

std::vector<Vec3> load_mesh_vertices(const fs::path& file, const std::string& label) {
  if (!supported_mesh(file))
    throw ConfigError(label + ": unsupported mesh format \"" + file.extension().string() +
                      "\" (STL, OBJ and DAE are read)");
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene = importer.ReadFile(file.string(), 0);
  if (scene == nullptr || scene->mRootNode == nullptr)
    throw ConfigError(label + ": cannot read mesh " + file.string() + " (" + importer.GetErrorString() + ")");
  std::vector<Vec3> out;
  collect_vertices(*scene, *scene->mRootNode, aiMatrix4x4(), out);
  if (out.empty()) throw ConfigError(label + ": mesh " + file.string() + " has no vertices");
  // Each position once (STL repeats a corner for every triangle that has it): the fit's PCA
  // weighs the shape, not how often a corner was written.
  const auto less = [](const Vec3& a, const Vec3& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() != b.y() ? a.y() < b.y() : a.z() < b.z();
  };
  std::sort(out.begin(), out.end(), less);
  out.erase(std::unique(out.begin(), out.end()), out.end());
  for (const Vec3& p : out)
    if (!p.allFinite()) throw ConfigError(label + ": mesh " + file.string() + " has a non-finite vertex");
  return out;
}

// -------------------------------------------------------------------------------------------
// URDF

namespace {

std::string q(const std::string& s) { return "\"" + s + "\""; }

std::string attr(const TiXmlElement& e, const char* name) {
  const char* v = e.Attribute(name);
  return v == nullptr ? std::string() : std::string(v);
}

/// console_bridge (liburdfdom's logging) collected instead of printed, while one parse runs.
class CaptureLog : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) errors.push_back(text);
  }
  std::vector<std::string> errors;
};

struct XmlLink {
  std::string name;
  int line = 0;
  std::vector<int> collision_lines;
  int order = 0;
};

struct XmlJoint {
  std::string name, type, parent, child;
  int line = 0;
};

class UrdfReader {
 public:
  UrdfReader(fs::path file, const UrdfOptions& options) : file_(std::move(file)), options_(options) {}

  RobotModel load();

 private:
  [[nodiscard]] std::string at(int line) const { return file_.string() + ":" + std::to_string(line); }
  [[noreturn]] void fail(int line, const std::string& element, const std::string& rule,
                         const std::string& got = "") const {
    throw ConfigError(yaml::message(at(line), element, rule, got));
  }
  [[noreturn]] void fail_option(const std::string& where, const std::string& key,
                                const std::string& rule) const {
    throw ConfigError(yaml::message(where.empty() ? file_.string() : where, key, rule));
  }

  void read_xml();
  void check_triple(const TiXmlElement* e, const char* attribute, const std::string& element,
                    bool nonzero) const;
  void check_tree();
  void parse_model();
  void select_chain();
  void read_overlay();
  void build_chain(RobotModel& m);
  void add_fixed_branches(RobotModel& m, const std::string& link, int moving, const Iso3& offset,
                          const std::set<std::string>& chain);
  void add_link(RobotModel& m, const std::string& name, int moving, const Iso3& offset);
  void add_capsules(RobotModel& m);
  void add_inertias(RobotModel& m) const;
  [[nodiscard]] fs::path resolve_mesh(const std::string& uri, int line, const std::string& element) const;
  void apply_overlay(RobotModel& m);
  void derive_cylinders(RobotModel& m) const;

  fs::path file_;
  UrdfOptions options_;
  std::string text_;
  std::map<std::string, XmlLink> links_;
  std::map<std::string, XmlJoint> joints_;
  std::map<std::string, std::string> parent_joint_;  // child link -> joint
  urdf::ModelInterfaceSharedPtr model_;
  std::string base_, tip_;
  std::vector<std::string> path_;  // joints from base to tip
  std::optional<yaml::Node> overlay_;
  double padding_m_ = 0.0;
  std::map<std::string, std::vector<Vec3>> mesh_cache_;
  std::vector<std::string> log_;  // liburdfdom's messages of a successful parse
};

void UrdfReader::check_triple(const TiXmlElement* e, const char* attribute, const std::string& element,
                              bool nonzero) const {
  if (e == nullptr) return;
  const char* v = e->Attribute(attribute);
  if (v == nullptr) return;
  const std::string text = v;
  std::istringstream in(text);
  std::string tok;
  double x[3] = {0, 0, 0};
  int count = 0;
  bool ok = true;
  while (in >> tok) {
    char* end = nullptr;
    const double d = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(d) || count >= 3) {
      ok = false;
      break;
    }
    x[count++] = d;
  }
  const std::string key = element + " " + e->Value() + " " + attribute;
  if (!ok || count != 3) fail(e->Row(), key, "must be 3 finite numbers", q(text));
  if (nonzero && x[0] == 0.0 && x[1] == 0.0 && x[2] == 0.0)
    fail(e->Row(), key, "must be a non-zero vector", q(text));
}

void UrdfReader::read_xml() {
  std::error_code ec;
  if (!fs::is_regular_file(file_, ec))
    throw ConfigError(file_.string() + ": cannot read robot description (" +
                      (ec ? ec.message() : std::string("not a regular file")) + ")");
  std::ifstream in(file_, std::ios::binary);
  if (!in) throw ConfigError(file_.string() + ": cannot read robot description (cannot open it)");
  std::ostringstream ss;
  ss << in.rdbuf();
  text_ = ss.str();
  TiXmlDocument doc;
  doc.Parse(text_.c_str());
  if (doc.Error())
    throw ConfigError(file_.string() + ":" + std::to_string(doc.ErrorRow()) + ":" +
                      std::to_string(doc.ErrorCol()) + ": XML syntax error: " + doc.ErrorDesc());
  const TiXmlElement* robot = doc.RootElement();
  if (robot == nullptr || std::string(robot->Value()) != "robot")
    fail(robot == nullptr ? 1 : robot->Row(), "<robot>", "the root element must be <robot>",
         robot == nullptr ? "" : "<" + std::string(robot->Value()) + ">");
  int order = 0;
  for (const TiXmlElement* e = robot->FirstChildElement("link"); e != nullptr;
       e = e->NextSiblingElement("link")) {
    XmlLink l;
    l.name = attr(*e, "name");
    l.line = e->Row();
    l.order = order++;
    if (l.name.empty()) fail(l.line, "link", "needs a non-empty name attribute");
    const std::string element = "link " + q(l.name);
    if (links_.count(l.name) != 0) fail(l.line, element, "duplicate link name");
    for (const TiXmlElement* c = e->FirstChildElement("collision"); c != nullptr;
         c = c->NextSiblingElement("collision")) {
      const std::string ce = element + " collision[" + std::to_string(l.collision_lines.size()) + "]";
      check_triple(c->FirstChildElement("origin"), "xyz", ce, false);
      check_triple(c->FirstChildElement("origin"), "rpy", ce, false);
      l.collision_lines.push_back(c->Row());
    }
    links_[l.name] = l;
  }
  static const std::set<std::string> kTypes = {"revolute", "continuous", "prismatic",
                                               "fixed",    "floating",   "planar"};
  for (const TiXmlElement* e = robot->FirstChildElement("joint"); e != nullptr;
       e = e->NextSiblingElement("joint")) {
    XmlJoint j;
    j.name = attr(*e, "name");
    j.type = attr(*e, "type");
    j.line = e->Row();
    if (j.name.empty()) fail(j.line, "joint", "needs a non-empty name attribute");
    const std::string element = "joint " + q(j.name);
    if (joints_.count(j.name) != 0) fail(j.line, element, "duplicate joint name");
    if (kTypes.count(j.type) == 0)
      fail(j.line, element, "unknown joint type (revolute, continuous, prismatic, fixed, floating, planar)",
           q(j.type));
    const TiXmlElement* parent = e->FirstChildElement("parent");
    const TiXmlElement* child = e->FirstChildElement("child");
    if (parent == nullptr) fail(j.line, element, "needs a <parent link=\"...\"/> element");
    if (child == nullptr) fail(j.line, element, "needs a <child link=\"...\"/> element");
    j.parent = attr(*parent, "link");
    j.child = attr(*child, "link");
    if (links_.count(j.parent) == 0) fail(parent->Row(), element, "parent link does not exist", q(j.parent));
    if (links_.count(j.child) == 0) fail(child->Row(), element, "child link does not exist", q(j.child));
    if (const auto it = parent_joint_.find(j.child); it != parent_joint_.end())
      fail(j.line, element, "child link already has the parent joint " + q(it->second), q(j.child));
    check_triple(e->FirstChildElement("origin"), "xyz", element, false);
    check_triple(e->FirstChildElement("origin"), "rpy", element, false);
    const bool movable = j.type == "revolute" || j.type == "continuous" || j.type == "prismatic";
    check_triple(e->FirstChildElement("axis"), "xyz", element, movable);
    if (movable) {
      const TiXmlElement* limit = e->FirstChildElement("limit");
      const std::string le = element + " limit";
      if (limit == nullptr) {
        fail(j.line, element,
             "needs a <limit velocity=\"...\"/> element" +
                 std::string(j.type == "continuous" ? "" : " with lower and upper"));
      }
      const auto number = [&](const char* name, bool required) -> double {
        const char* v = limit->Attribute(name);
        if (v == nullptr) {
          if (required) fail(limit->Row(), le + " " + name, "required attribute is missing");
          return 0.0;
        }
        char* end = nullptr;
        const double d = std::strtod(v, &end);
        if (end == v || *end != '\0' || !std::isfinite(d))
          fail(limit->Row(), le + " " + name, "must be a finite number", q(v));
        return d;
      };
      const double velocity = number("velocity", true);
      if (!(velocity > 0.0)) fail(limit->Row(), le + " velocity", "must be > 0", q(attr(*limit, "velocity")));
      if (j.type != "continuous") {
        const double lo = number("lower", true);
        const double hi = number("upper", true);
        if (!(lo < hi))
          fail(limit->Row(), le, "lower must be < upper",
               "lower " + attr(*limit, "lower") + ", upper " + attr(*limit, "upper"));
      }
    }
    parent_joint_[j.child] = j.name;
    joints_[j.name] = j;
  }
}

void UrdfReader::check_tree() {
  // Every link has at most one parent (read_xml); a cycle is a walk up the parents that
  // comes back to where it started.
  for (const auto& [name, link] : links_) {
    std::vector<std::string> walk{name};
    std::string cur = name;
    while (true) {
      const auto it = parent_joint_.find(cur);
      if (it == parent_joint_.end()) break;
      cur = joints_.at(it->second).parent;
      if (cur == name) {
        std::string cycle;
        for (const auto& l : walk) cycle = " -> " + l + cycle;
        cycle = name + cycle;
        const XmlJoint& j = joints_.at(parent_joint_.at(name));
        fail(j.line, "joint " + q(j.name), "the links form a cycle (" + cycle + ")");
      }
      if (walk.size() > links_.size()) break;  // a cycle above, found from its own links
      walk.push_back(cur);
    }
  }
  int roots = 0;
  for (const auto& [name, link] : links_) roots += parent_joint_.count(name) == 0 ? 1 : 0;
  if (roots == 0) fail(1, "<robot>", "has no root link (every link has a parent)");
}

void UrdfReader::parse_model() {
  static std::mutex log_mutex;  // console_bridge's handler is process-wide
  const std::lock_guard<std::mutex> lock(log_mutex);
  CaptureLog capture;
  console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
  console_bridge::useOutputHandler(&capture);
  try {
    model_ = urdf::parseURDF(text_);
  } catch (const std::exception& e) {
    capture.errors.emplace_back(e.what());
    model_.reset();
  }
  console_bridge::useOutputHandler(previous);
  log_ = capture.errors;
  if (!model_) {
    std::string why = capture.errors.empty() ? std::string("liburdfdom rejected it") : capture.errors.front();
    for (std::size_t i = 1; i < capture.errors.size(); ++i) why += "; " + capture.errors[i];
    throw ConfigError(file_.string() + ": URDF: " + why);
  }
}

void UrdfReader::select_chain() {
  base_ = options_.base_link.empty() ? model_->getRoot()->name : options_.base_link;
  if (links_.count(base_) == 0)
    fail_option(options_.base_link_where, "robot.base_link", "no link " + q(base_) + " in " + file_.string());
  if (!options_.tip_link.empty()) {
    tip_ = options_.tip_link;
    if (links_.count(tip_) == 0)
      fail_option(options_.tip_link_where, "robot.tip_link", "no link " + q(tip_) + " in " + file_.string());
  } else {
    // The longest chain below the base: most movable joints, then most links, then file order.
    struct Best {
      int movable = -1, links = -1, order = 0;
      std::string link;
    } best;
    std::vector<std::tuple<std::string, int, int>> stack{{base_, 0, 0}};
    while (!stack.empty()) {
      const auto [link, movable, count] = stack.back();
      stack.pop_back();
      const int order = links_.at(link).order;
      if (movable > best.movable || (movable == best.movable && count > best.links) ||
          (movable == best.movable && count == best.links && order < best.order))
        best = {movable, count, order, link};
      for (const auto& [jn, j] : joints_) {
        if (j.parent != link) continue;
        const bool mov = j.type == "revolute" || j.type == "continuous" || j.type == "prismatic";
        stack.emplace_back(j.child, movable + (mov ? 1 : 0), count + 1);
      }
    }
    tip_ = best.link;
  }
  const std::string tip_where = options_.tip_link_where.empty() ? file_.string() : options_.tip_link_where;
  path_.clear();
  for (std::string cur = tip_; cur != base_;) {
    const auto it = parent_joint_.find(cur);
    if (it == parent_joint_.end())
      throw ConfigError(yaml::message(tip_where, "robot.tip_link",
                                      "link " + q(tip_) + " is not below the base link " + q(base_)));
    path_.push_back(it->second);
    cur = joints_.at(it->second).parent;
  }
  std::reverse(path_.begin(), path_.end());
  int movable = 0;
  for (const auto& jn : path_) {
    const XmlJoint& j = joints_.at(jn);
    if (j.type == "floating" || j.type == "planar")
      fail(j.line, "joint " + q(jn),
           "type " + j.type + " cannot be part of the chain (revolute, continuous, prismatic, fixed)");
    if (j.type != "fixed") ++movable;
  }
  if (movable == 0)
    throw ConfigError(
        yaml::message(tip_where, "robot.tip_link",
                      "the chain from " + q(base_) + " to " + q(tip_) + " has no movable joint"));
  if (movable > kMaxJoints)
    throw ConfigError(yaml::message(tip_where, "robot.tip_link",
                                    "the chain from " + q(base_) + " to " + q(tip_) + " has " +
                                        std::to_string(movable) + " movable joints (at most " +
                                        std::to_string(kMaxJoints) + ")"));
}

Iso3 to_iso(const urdf::Pose& p) {
  Iso3 t = Iso3::Identity();
  double x = 0, y = 0, z = 0, w = 1;
  p.rotation.getQuaternion(x, y, z, w);
  t.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  t.translation() = Vec3(p.position.x, p.position.y, p.position.z);
  return t;
}

void UrdfReader::read_overlay() {
  fs::path file = options_.overlay;
  if (file.empty()) {
    const fs::path guess = file_.parent_path() / (file_.stem().string() + ".overlay.yaml");
    std::error_code ec;
    if (fs::exists(guess, ec)) file = guess;
  }
  if (file.empty()) return;
  overlay_ = yaml::load_file(file, "robot overlay");
  if (overlay_->is_null()) {
    overlay_.reset();
    return;
  }
  overlay_->allow_only({"home", "base", "flange", "tool", "capsule_padding_m", "velocity_max",
                        "acceleration_max", "cylinders", "preparatory"});
  if (const auto p = overlay_->find("capsule_padding_m")) padding_m_ = p->number(yaml::at_least(0.0));
}

void UrdfReader::add_link(RobotModel& m, const std::string& name, int moving, const Iso3& offset) {
  if (m.num_links >= kMaxLinks)
    fail(links_.at(name).line, "link " + q(name),
         "more than " + std::to_string(kMaxLinks) + " links on the chain and fixed to it");
  LinkSpec& l = m.links[static_cast<std::size_t>(m.num_links++)];
  l.name = name;
  l.moving_link = moving;
  l.offset = offset;
}

void UrdfReader::add_fixed_branches(RobotModel& m, const std::string& link, int moving, const Iso3& offset,
                                    const std::set<std::string>& chain) {
  const urdf::LinkConstSharedPtr l = model_->getLink(link);
  if (!l) return;
  for (const auto& j : l->child_joints) {
    if (j->type != urdf::Joint::FIXED || chain.count(j->child_link_name) != 0) continue;
    const Iso3 child = offset * to_iso(j->parent_to_joint_origin_transform);
    add_link(m, j->child_link_name, moving, child);
    add_fixed_branches(m, j->child_link_name, moving, child, chain);
  }
}

void UrdfReader::build_chain(RobotModel& m) {
  m.convention = DhConvention::kUrdf;
  m.name = model_->getName().empty() ? file_.stem().string() : model_->getName();
  std::set<std::string> chain{base_};
  for (const auto& jn : path_) chain.insert(joints_.at(jn).child);
  add_link(m, base_, 0, Iso3::Identity());
  add_fixed_branches(m, base_, 0, Iso3::Identity(), chain);
  Iso3 acc = Iso3::Identity();  // from the last moving frame to the current link
  int n = 0;
  for (const auto& jn : path_) {
    const urdf::JointConstSharedPtr j = model_->getJoint(jn);
    if (!j) fail(joints_.at(jn).line, "joint " + q(jn), "missing from liburdfdom's model");
    const Iso3 origin = to_iso(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) {
      acc = acc * origin;
    } else {
      const auto k = static_cast<std::size_t>(n);
      JointSpec& js = m.joints[k];
      js.origin = acc * origin;
      js.axis = Vec3(j->axis.x, j->axis.y, j->axis.z).normalized();
      js.type = j->type == urdf::Joint::PRISMATIC    ? JointType::kPrismatic
                : j->type == urdf::Joint::CONTINUOUS ? JointType::kContinuous
                                                     : JointType::kRevolute;
      m.joint_names[k] = jn;
      JointLimits& l = m.limits[k];
      l.velocity_max_rad_s = j->limits->velocity;
      if (js.type == JointType::kContinuous) {
        l.position_min_rad = -kContinuousJointLimitRad;
        l.position_max_rad = kContinuousJointLimitRad;
      } else {
        l.position_min_rad = j->limits->lower;
        l.position_max_rad = j->limits->upper;
      }
      l.acceleration_max_rad_s2 = kDefaultAccelerationLimit;
      acc = Iso3::Identity();
      ++n;
    }
    add_link(m, j->child_link_name, n, acc);
    add_fixed_branches(m, j->child_link_name, n, acc, chain);
  }
  m.num_joints = n;
  m.flange = acc;  // the tip link; the overlay's flange follows it
  m.home = JointVec::Zero(n);
  for (int i = 0; i < n; ++i) {
    const JointLimits& l = m.limits[static_cast<std::size_t>(i)];
    if (l.position_min_rad > 0.0 || l.position_max_rad < 0.0)
      m.home(i) = 0.5 * (l.position_min_rad + l.position_max_rad);
  }
}

fs::path UrdfReader::resolve_mesh(const std::string& uri, int line, const std::string& element) const {
  std::vector<fs::path> tried;
  static constexpr std::string_view kPackage = "package://";
  static constexpr std::string_view kFile = "file://";
  if (uri.rfind(kPackage, 0) == 0) {
    const std::string rest = uri.substr(kPackage.size());
    const auto slash = rest.find('/');
    const std::string package = slash == std::string::npos ? rest : rest.substr(0, slash);
    const std::string inner = slash == std::string::npos ? std::string() : rest.substr(slash + 1);
    std::vector<fs::path> roots = options_.package_paths;
    if (roots.empty()) roots = {file_.parent_path(), file_.parent_path().parent_path()};
    for (const fs::path& r : roots) {
      tried.push_back((r / package / inner).lexically_normal());
      tried.push_back((r / inner).lexically_normal());
    }
  } else if (uri.rfind(kFile, 0) == 0) {
    tried.emplace_back(uri.substr(kFile.size()));
  } else if (fs::path(uri).is_absolute()) {
    tried.emplace_back(uri);
  } else {
    tried.push_back((file_.parent_path() / uri).lexically_normal());
  }
  for (const fs::path& p : tried) {
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return p;
  }
  std::string list;
  for (const fs::path& p : tried) list += (list.empty() ? "" : ", ") + p.string();
  fail(line, element, "mesh not found (tried " + list + ")", q(uri));
}

void UrdfReader::add_capsules(RobotModel& m) {
  for (int li = 0; li < m.num_links; ++li) {
    const LinkSpec& ls = m.links[static_cast<std::size_t>(li)];
    const urdf::LinkConstSharedPtr link = model_->getLink(ls.name);
    if (!link) continue;
    const XmlLink& xl = links_.at(ls.name);
    if (link->collision_array.size() != xl.collision_lines.size()) {
      std::string why;
      for (const auto& e : log_) why += "; " + e;
      fail(xl.line, "link " + q(ls.name),
           "liburdfdom read " + std::to_string(link->collision_array.size()) + " of its " +
               std::to_string(xl.collision_lines.size()) + " <collision> elements" + why);
    }
    for (std::size_t k = 0; k < link->collision_array.size(); ++k) {
      const urdf::Collision& col = *link->collision_array[k];
      const int line = k < xl.collision_lines.size() ? xl.collision_lines[k] : xl.line;
      const std::string element = "link " + q(ls.name) + " collision[" + std::to_string(k) + "]";
      if (!col.geometry) fail(line, element, "needs a <geometry> element");
      const Iso3 t = ls.offset * to_iso(col.origin);  // collision frame in the moving link's frame
      FittedCapsule cap;
      switch (col.geometry->type) {
        case urdf::Geometry::SPHERE: {
          const auto& s = static_cast<const urdf::Sphere&>(*col.geometry);
          cap.from_m = cap.to_m = t.translation();
          cap.radius_m = s.radius;
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto& c = static_cast<const urdf::Cylinder&>(*col.geometry);
          cap.from_m = t * Vec3(0, 0, -0.5 * c.length);
          cap.to_m = t * Vec3(0, 0, 0.5 * c.length);
          cap.radius_m = c.radius;
          break;
        }
        case urdf::Geometry::BOX: {
          const auto& b = static_cast<const urdf::Box&>(*col.geometry);
          std::vector<Vec3> corners;
          for (int c = 0; c < 8; ++c)
            corners.push_back(t * Vec3((c & 1 ? 0.5 : -0.5) * b.dim.x, (c & 2 ? 0.5 : -0.5) * b.dim.y,
                                       (c & 4 ? 0.5 : -0.5) * b.dim.z));
          cap = fit_capsule(corners);
          break;
        }
        case urdf::Geometry::MESH: {
          const auto& mesh = static_cast<const urdf::Mesh&>(*col.geometry);
          const Vec3 scale(mesh.scale.x, mesh.scale.y, mesh.scale.z);
          if (!scale.allFinite() || !(scale.minCoeff() > 0.0))
            fail(line, element, "mesh scale must be 3 finite numbers > 0");
          if (!supported_mesh(mesh.filename))
            fail(line, element, "unsupported mesh format (STL, OBJ and DAE are read)", q(mesh.filename));
          const fs::path p = resolve_mesh(mesh.filename, line, element);
          auto it = mesh_cache_.find(p.string());
          if (it == mesh_cache_.end())
            it = mesh_cache_.emplace(p.string(), load_mesh_vertices(p, at(line) + ": " + element)).first;
          std::vector<Vec3> pts;
          pts.reserve(it->second.size());
          for (const Vec3& v : it->second) pts.push_back(t * Vec3(v.cwiseProduct(scale)));
          cap = fit_capsule(pts);
          break;
        }
      }
      if (!(cap.radius_m > 0.0) && !(padding_m_ > 0.0))
        fail(line, element, "collision geometry has zero size (no capsule)");
      if (m.num_capsules >= kMaxCapsules)
        fail(line, element, "more than " + std::to_string(kMaxCapsules) + " collision elements on the chain");
      CapsuleSpec& cs = m.capsules[static_cast<std::size_t>(m.num_capsules++)];
      cs.link = ls.moving_link;
      cs.from_m = cap.from_m;
      cs.to_m = cap.to_m;
      cs.radius_m = cap.radius_m + padding_m_;
    }
  }
}

void UrdfReader::derive_cylinders(RobotModel& m) const {
  // Section 2.2 with two cylinders split at the elbow (joint e = (n + 1) / 2): the upper arm
  // from link 2 (link 1 for short chains) to link e - 1, the lower arm from link e to the tip.
  const int n = m.num_joints;
  struct Run {
    const char* name;
    int first, last;
  };
  std::vector<Run> runs;
  const int e = (n + 1) / 2;
  if (n >= 3) {
    runs.push_back({"upper_arm", e - 1 >= 2 ? 2 : 1, e - 1});
    runs.push_back({"lower_arm", e, n});
  } else {
    runs.push_back({"arm", 1, n});
  }
  LinkFrames frames;
  forward_kinematics(m, m.home, frames);
  m.num_cylinders = 0;
  for (const Run& r : runs) {
    CylinderSpec& c = m.cylinders[static_cast<std::size_t>(m.num_cylinders)];
    c = CylinderSpec{};
    c.name = r.name;
    c.attached_link = r.first;
    c.first_covered_link = r.first;
    c.last_covered_link = r.last;
    // Repulsive joints as in the shipped robot files: the joint that moves the attached link and
    // the one before it.
    for (int j = std::max(1, r.first - 1); j <= r.first; ++j)
      c.repulsive_joints[static_cast<std::size_t>(j - 1)] = true;
    // The axis runs from the attached link's origin toward the end of the run (at home).
    const Iso3& f = frames.frames[static_cast<std::size_t>(r.first)];
    const Vec3 end = r.last == n ? frames.flange.translation()
                                 : frames.frames[static_cast<std::size_t>(r.last) + 1].translation();
    const Vec3 dir = f.linear().transpose() * (end - f.translation());
    c.offset = Iso3::Identity();
    if (dir.norm() > 1e-6)
      c.offset.linear() =
          Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), dir.normalized()).toRotationMatrix();
    double len = 0.0;
    for (int l = r.first; l <= r.last; ++l) len += link_length(m, frames, l);
    c.length_m = len;
    bool covered = false;
    for (int k = 0; k < m.num_capsules; ++k) {
      const int l = m.capsules[static_cast<std::size_t>(k)].link;
      covered = covered || (l >= r.first && l <= r.last);
    }
    // A run without geometry or length gives no cylinder (load_robot(const Config&) needs one).
    if (!covered || !(len > 0.0)) continue;
    ++m.num_cylinders;
    c.radius_m = minimal_cylinder_radius(m, m.num_cylinders - 1, 200, 1);
  }
}

void UrdfReader::apply_overlay(RobotModel& m) {
  if (!overlay_) return;
  const yaml::Node& o = *overlay_;
  // One number for every joint or one per joint, each > 0.
  const auto per_joint = [&](const char* key, const char* noun, double JointLimits::*field) {
    const auto a = o.find(key);
    if (!a) return;
    if (a->is_list()) {
      const auto n = static_cast<std::size_t>(m.num_joints);
      const auto items = a->items(n, n, noun);
      for (std::size_t i = 0; i < n; ++i) m.limits[i].*field = detail::positive(items[i]);
    } else {
      const double v = detail::positive(*a);
      for (int i = 0; i < m.num_joints; ++i) m.limits[static_cast<std::size_t>(i)].*field = v;
    }
  };
  per_joint("velocity_max", "velocities (rad/s, m/s for prismatic joints)", &JointLimits::velocity_max_rad_s);
  per_joint("acceleration_max", "accelerations (rad/s^2, m/s^2 for prismatic joints)",
            &JointLimits::acceleration_max_rad_s2);
  if (o.find("home")) detail::read_home(o, m);
  if (const auto b = o.find("base")) m.base = detail::read_pose(*b);
  if (const auto f = o.find("flange")) m.flange = m.flange * detail::read_pose(*f);
  if (const auto t = o.find("tool")) m.tool = detail::read_pose(*t);
}

bool any_mass(const std::array<double, kMaxJoints>& mass) {
  return std::any_of(mass.begin(), mass.end(), [](double x) { return x > 0.0; });
}

/// Every link's <inertial> lumped into the moving link it is fixed to (parallel-axis theorem);
/// has_inertia when every moving link has mass and every <inertial> is a rigid body's
/// (inertia_note says why not otherwise).
void UrdfReader::add_inertias(RobotModel& m) const {
  std::array<double, kMaxJoints> mass{};
  std::array<Vec3, kMaxJoints> first_moment{};  // sum m_k c_k
  first_moment.fill(Vec3::Zero());
  struct Part {
    double mass;
    Vec3 com;
    Mat3 inertia;  // about the part's own centre of mass, in the moving link's frame
  };
  std::array<std::vector<Part>, kMaxJoints> parts;
  for (int k = 0; k < m.num_links; ++k) {
    const LinkSpec& ls = m.links[static_cast<std::size_t>(k)];
    if (ls.moving_link < 1) continue;  // the base does not move
    const urdf::LinkConstSharedPtr link = model_->getLink(ls.name);
    if (!link || !link->inertial) continue;
    const urdf::Inertial& in = *link->inertial;
    LinkInertia li;
    li.mass_kg = in.mass;
    li.inertia_kg_m2 << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    if (in.mass == 0.0) continue;  // a massless marker link: ignored (whatever inertia it states)
    const std::string rule = detail::check_inertia(li);
    if (!rule.empty()) {  // CAD exports often break the triangle inequality: no inertias, a note
      m.has_inertia = false;
      m.inertias.fill(LinkInertia{});
      m.inertia_note = yaml::message(at(links_.at(ls.name).line), "link " + q(ls.name) + " inertial", rule);
      return;
    }
    const Iso3 t = ls.offset * to_iso(in.origin);  // inertial frame in the moving link's frame
    const auto j = static_cast<std::size_t>(ls.moving_link - 1);
    parts[j].push_back({in.mass, t.translation(), t.linear() * li.inertia_kg_m2 * t.linear().transpose()});
    mass[j] += in.mass;
    first_moment[j] += in.mass * t.translation();
  }
  m.has_inertia = m.num_joints > 0;
  for (int i = 0; i < m.num_joints; ++i) {
    const auto j = static_cast<std::size_t>(i);
    if (!(mass[j] > 0.0)) {
      if (m.has_inertia && m.inertia_note.empty() && any_mass(mass))
        m.inertia_note = "joint " + q(m.joint_names[j]) + " moves no link with mass: no inertias";
      m.has_inertia = false;
      continue;
    }
    LinkInertia& li = m.inertias[j];
    li.mass_kg = mass[j];
    li.com_m = first_moment[j] / mass[j];
    li.inertia_kg_m2.setZero();
    for (const Part& p : parts[j]) {
      const Vec3 d = p.com - li.com_m;
      li.inertia_kg_m2 += p.inertia + p.mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
    }
  }
  if (!m.has_inertia) m.inertias.fill(LinkInertia{});
}

RobotModel UrdfReader::load() {
  read_xml();
  check_tree();
  parse_model();
  select_chain();
  read_overlay();
  RobotModel m;
  m.source = file_;
  build_chain(m);
  add_inertias(m);
  apply_overlay(m);
  add_capsules(m);
  if (overlay_ && overlay_->find("cylinders")) {
    detail::read_cylinders(*overlay_, m);
  } else {
    derive_cylinders(m);
  }
  if (overlay_) {
    detail::read_preparatory(*overlay_, m);
    if (overlay_->find("cylinders") || overlay_->find("preparatory")) detail::derive_at_home(*overlay_, m);
  }
  return m;
}

}  // namespace

RobotModel load_urdf(const fs::path& file, const UrdfOptions& options) {
  return UrdfReader(file, options).load();
}

}  // namespace proxguard
