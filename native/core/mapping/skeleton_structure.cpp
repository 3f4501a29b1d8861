// The mapping of a skeleton by hierarchy and rest pose (see skeleton_structure.h).
#include "mapping/skeleton_structure.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "base/error.h"
#include "mapping/bone_names.h"
#include "motion/skeleton.h"

namespace dancelm {
namespace {

constexpr double kPi = 3.14159265358979323846;

int J(const char* name) { return smpl_joint_index(name); }

// A signed world axis when `v` lies within 15 degrees of one, else `v`.
Vec3 snapped(const Vec3& v) {
  int axis = 0;
  v.cwiseAbs().maxCoeff(&axis);
  Vec3 a = Vec3::Zero();
  a[axis] = v[axis] > 0 ? 1.0 : -1.0;
  return a.dot(v) > std::cos(15.0 * kPi / 180.0) ? a : v;
}

struct Unit {
  const char* label;
  double metres;
};
const Unit kUnits[] = {{"metres", 1.0},    {"centimetres", 0.01}, {"millimetres", 0.001},
                       {"inches", 0.0254}, {"decimetres", 0.1},   {"feet", 0.3048}};

class Structure {
 public:
  Structure(const SkeletonInput& s, const std::string& what) : s_(s), what_(what) {
    const int n = s.size();
    children_.resize(n);
    depth_.assign(n, 0);
    for (int j = 0; j < n; ++j)
      if (s.parents[j] >= 0) children_[s.parents[j]].push_back(j);
    // Depths, parents before children (validate() ruled out cycles).
    std::vector<int> stack;
    for (int j = 0; j < n; ++j)
      if (s.parents[j] < 0) stack.push_back(j);
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      order_.push_back(j);
      for (int c : children_[j]) {
        depth_[c] = depth_[j] + 1;
        stack.push_back(c);
      }
    }
    const std::string common = common_first_word(s.names);
    info_.reserve(n);
    for (const auto& name : s.names) info_.push_back(analyse_bone_name(name, common));
    helper_.assign(n, false);
    for (int j : order_)
      helper_[j] = info_[j].helper || (s.parents[j] >= 0 && helper_[s.parents[j]]);
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const auto& p : s.rest_positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    extent_ = n ? (hi - lo).norm() : 0.0;
    eps_ = std::max(1e-9, 1e-4 * extent_);
  }

  StructureMap run() {
    out_.match.profile = "";
    out_.confidence.assign(kSmplJointCount, 0.0);
    out_.reasons.assign(kSmplJointCount, "");
    if (s_.size() == 0) {
      out_.problems.push_back("the skeleton has no joints");
      return out_;
    }
    if (!(extent_ > 0.0) || !std::isfinite(extent_)) {
      out_.problems.push_back("every joint is at one place at rest: the rest pose says nothing");
      return out_;
    }
    find_extremities();
    if (!out_.problems.empty()) return out_;
    if (!find_centres()) return out_;
    if (!map_chains()) return out_;
    if (!find_rest_frame()) return out_;
    assign_sides();
    if (!one_use_each()) return out_;
    score();
    out_.ok = true;
    return out_;
  }

 private:
  const Vec3& P(int j) const { return s_.rest_positions[j]; }

  bool usable(int j) const { return !helper_[j]; }

  // The candidate of a part and side nearest the top of the hierarchy (-1: none).
  int named(BodyPart part, Side side, int exclude = -1) const {
    int best = -1;
    for (int j : order_) {
      if (!usable(j) || info_[j].part != part || info_[j].side != side || j == exclude) continue;
      if (exclude >= 0 && (is_ancestor(j, exclude) || is_ancestor(exclude, j))) continue;
      if (best < 0 || depth_[j] < depth_[best]) best = j;
    }
    return best;
  }

  // A pair of one part, by side names, else two side-less ones (sides from the rest pose).
  std::array<int, 2> pair_of(BodyPart part) const {
    std::array<int, 2> p{named(part, Side::kLeft), named(part, Side::kRight)};
    if (p[0] >= 0 && p[1] >= 0 && !is_ancestor(p[0], p[1]) && !is_ancestor(p[1], p[0])) return p;
    const int a = named(part, Side::kNone);
    const int b = a >= 0 ? named(part, Side::kNone, a) : -1;
    if (a >= 0 && b >= 0) return {a, b};
    return p;
  }

  bool is_ancestor(int a, int b) const {  // a above b (or a == b)
    while (b >= 0 && depth_[b] > depth_[a]) b = s_.parents[b];
    return b == a;
  }

  // The lowest common ancestor, or -1 (a or b is -1, or they are in different trees).
  int lca(int a, int b) const {
    if (a < 0 || b < 0) return -1;
    while (depth_[a] > depth_[b]) a = s_.parents[a];
    while (depth_[b] > depth_[a]) b = s_.parents[b];
    while (a != b) {
      a = s_.parents[a];
      b = s_.parents[b];
      if (a < 0 || b < 0) return -1;
    }
    return a;
  }

  // Joints from `top` (exclusive) down to `bottom` (inclusive).
  std::vector<int> path(int top, int bottom) const {
    std::vector<int> p;
    for (int j = bottom; j >= 0 && j != top; j = s_.parents[j]) p.push_back(j);
    std::reverse(p.begin(), p.end());
    return p;
  }

  struct Kept {
    int joint;
    std::vector<int> twists;  // twist bones after it, sharing its rotation
  };

  // A chain's bones as the rules count them (helpers aside, twists joined to the bone above,
  // of joints at one place the last).
  std::vector<Kept> kept(int top, const std::vector<int>& chain) const {
    std::vector<Kept> out;
    for (int j : chain) {
      if (helper_[j]) continue;
      if (info_[j].twist && !out.empty() && j != chain.back()) {
        out.back().twists.push_back(j);
        continue;
      }
      const Vec3 previous = out.empty() ? P(top) : P(out.back().joint);
      if (!out.empty() && (P(j) - previous).norm() < eps_ && out.back().twists.empty()) {
        out.back().joint = j;
        continue;
      }
      out.push_back({j, {}});
    }
    return out;
  }

  void find_extremities() {
    hands_ = pair_of(BodyPart::kHand);
    feet_ = pair_of(BodyPart::kFoot);
    head_ = -1;
    for (int j : order_)
      if (usable(j) && info_[j].part == BodyPart::kHead && info_[j].side == Side::kNone &&
          (head_ < 0 || depth_[j] < depth_[head_]))
        head_ = j;
    if (head_ < 0) out_.problems.push_back("no head: no bone is named as a head");
    for (int k = 0; k < 2; ++k)
      if (hands_[k] < 0)
        out_.problems.push_back(std::string("no ") + (k ? "right" : "left") +
                                " hand: no bone is named as a hand or wrist on that side");
    const bool any_foot = feet_[0] >= 0 || feet_[1] >= 0;
    if (any_foot && (feet_[0] < 0 || feet_[1] < 0))
      out_.problems.push_back(std::string("no ") + (feet_[0] < 0 ? "left" : "right") +
                              " foot: no bone is named as a foot or ankle on that side");
    if (!any_foot) feet_ = {-1, -1};
  }

  bool find_centres() {
    chest_ = lca(lca(hands_[0], hands_[1]), head_);
    if (chest_ < 0 || chest_ == head_ || chest_ == hands_[0] || chest_ == hands_[1]) {
      out_.problems.push_back("the hands (" + s_.names[hands_[0]] + ", " + s_.names[hands_[1]] +
                              ") and the head (" + s_.names[head_] +
                              ") do not branch from one chest joint");
      return false;
    }
    if (feet_[0] >= 0) {
      pelvis_ = lca(lca(feet_[0], feet_[1]), head_);
      if (pelvis_ < 0 || pelvis_ == feet_[0] || pelvis_ == feet_[1] || pelvis_ == head_) {
        out_.problems.push_back("the feet (" + s_.names[feet_[0]] + ", " + s_.names[feet_[1]] +
                                ") and the head do not branch from one pelvis joint");
        return false;
      }
      if (!is_ancestor(pelvis_, chest_)) {
        out_.problems.push_back("the arms branch off (at " + s_.names[chest_] +
                                ") below the legs (at " + s_.names[pelvis_] + ")");
        return false;
      }
    } else {
      out_.upper_body_only = true;
      // The hips-named joint nearest the chest on the way up, else the top of the hierarchy.
      pelvis_ = chest_;
      for (int j = s_.parents[chest_]; j >= 0; j = s_.parents[j]) {
        if (info_[j].part == BodyPart::kHips) {
          pelvis_ = j;
          break;
        }
        if (info_[j].part != BodyPart::kRoot || pelvis_ == chest_) pelvis_ = j;
      }
    }
    return true;
  }

  void set(int smpl, int joint, double base, const std::string& reason,
           std::initializer_list<BodyPart> expected, std::vector<int> chain = {},
           const char* mode = "") {
    out_.match.bones[smpl] = s_.names[joint];
    for (int c : chain) out_.match.chains[smpl].push_back(s_.names[c]);
    out_.match.chain_modes[smpl] = chain.empty() ? "" : mode;
    const BodyPart part = info_[joint].part;
    std::string evidence;
    double confidence = base;
    if (std::find(expected.begin(), expected.end(), part) != expected.end()) {
      evidence = "the name agrees";
    } else if (part == BodyPart::kNone) {
      evidence = "the name says nothing";
      confidence -= 0.15;
    } else {
      evidence = std::string("the name suggests ") + body_part_name(part) + "; the chain decides";
      confidence -= 0.3;
    }
    out_.confidence[smpl] = confidence;
    out_.reasons[smpl] = reason + "; " + evidence;
    joint_of_[smpl] = joint;
  }

  bool map_chains() {
    joint_of_.assign(kSmplJointCount, -1);
    // Spine: pelvis (exclusive) to chest (inclusive), shared out over spine1..spine3.
    if (pelvis_ != chest_) {
      const auto spine = kept(pelvis_, path(pelvis_, chest_));
      const size_t n = spine.size();
      std::array<size_t, 3> sizes{};
      if (n == 1)
        sizes = {0, 0, 1};
      else if (n == 2)
        sizes = {1, 0, 1};
      else
        sizes = {n / 3, n / 3 + (n % 3 == 2 ? 1 : 0), n / 3 + (n % 3 >= 1 ? 1 : 0)};
      size_t at = 0;
      for (int g = 0; g < 3; ++g) {
        if (sizes[g] == 0) continue;
        std::vector<int> chain;
        for (size_t k = at; k < at + sizes[g]; ++k) {
          if (k > at) chain.push_back(spine[k].joint);
          chain.insert(chain.end(), spine[k].twists.begin(), spine[k].twists.end());
        }
        std::string reason =
            "spine bone " + std::to_string(at + 1) +
            (sizes[g] > 1 ? " (and the next " + std::to_string(sizes[g] - 1) + " in its chain)"
                          : "") +
            " of " + std::to_string(n) + " from the pelvis to the chest";
        if (g == 2) reason += ", the chest being where the arms and the neck branch off";
        set(J(g == 0   ? "spine1"
              : g == 1 ? "spine2"
                       : "spine3"),
            spine[at].joint, g == 2 ? 0.95 : 0.9, reason, {BodyPart::kSpine}, chain, "bend");
        at += sizes[g];
      }
    }
    set(J("pelvis"), pelvis_, 0.95,
        out_.upper_body_only ? "the lowest joint of the spine (no legs)"
                             : "where the legs and the spine meet",
        {BodyPart::kHips, BodyPart::kRoot});
    // Neck and head.
    const auto neck = kept(chest_, path(chest_, head_));
    if (neck.size() >= 2) {
      std::vector<int> chain;
      for (size_t k = 0; k + 1 < neck.size(); ++k) {
        if (k > 0) chain.push_back(neck[k].joint);
        chain.insert(chain.end(), neck[k].twists.begin(), neck[k].twists.end());
      }
      set(J("neck"), neck[0].joint, 0.9, "the first bone from the chest to the head",
          {BodyPart::kNeck}, chain, "bend");
    }
    set(J("head"), head_, 0.95, "named as the head, at the end of the neck", {BodyPart::kHead});
    // Arms and legs, sides by name for now (assign_sides swaps them by the rest pose).
    for (int k = 0; k < 2; ++k) {
      // A limb starts below where its pair meets (Daz's pelvis bone carries both thighs; a
      // joint both arms hang from is no part of either).
      const int arms_meet = lca(hands_[0], hands_[1]);
      const auto arm = kept(arms_meet, path(arms_meet, hands_[k]));
      if (arm.size() < 3) {
        out_.problems.push_back("the arm from " + s_.names[chest_] + " to " + s_.names[hands_[k]] +
                                " has " + std::to_string(arm.size()) +
                                " bones; expected upper arm, forearm and hand");
        return false;
      }
      arms_[k] = arm;
      if (feet_[0] < 0) continue;
      const int legs_meet = lca(feet_[0], feet_[1]);
      const auto leg = kept(legs_meet, path(legs_meet, feet_[k]));
      if (leg.size() < 3) {
        out_.problems.push_back("the leg from " + s_.names[pelvis_] + " to " + s_.names[feet_[k]] +
                                " has " + std::to_string(leg.size()) +
                                " bones; expected thigh, shin and foot");
        return false;
      }
      legs_[k] = leg;
    }
    return true;
  }

  // The child of `joint` towards its farthest end (by name preference first), past joints at
  // its own place; -1 when it has none but helpers.
  int child_towards(int joint, bool middle_finger) const {
    int best = -1;
    double best_reach = -1.0;
    for (int c : children_[joint]) {
      if (helper_[c] || info_[c].twist) continue;
      bool preferred = false;
      if (middle_finger)
        for (const auto& w : info_[c].words) preferred = preferred || w == "middle" || w == "mid";
      const double r = reach(c, joint) + (preferred ? 1e6 * (extent_ + 1.0) : 0.0);
      if (r > best_reach) {
        best_reach = r;
        best = c;
      }
    }
    while (best >= 0 && (P(best) - P(joint)).norm() < eps_) {
      int next = -1;
      for (int c : children_[best])
        if (!helper_[c] && (next < 0 || reach(c, joint) > reach(next, joint))) next = c;
      if (next < 0) break;
      best = next;
    }
    return best;
  }

  double reach(int j, int from) const {
    double r = (P(j) - P(from)).norm();
    for (int c : children_[j])
      if (!helper_[c]) r = std::max(r, reach(c, from));
    return r;
  }

  bool find_rest_frame() {
    auto orthogonal = [](const Vec3& v, const Vec3& up) { return v - v.dot(up) * up; };
    Vec3 up;
    if (!out_.upper_body_only) {
      up = P(pelvis_) - 0.5 * (P(legs_[0].back().joint) + P(legs_[1].back().joint));
    } else {
      up = P(head_) - P(pelvis_);
    }
    if (!(up.norm() > eps_)) {
      out_.problems.push_back("the rest pose has no up: the pelvis is level with the ankles");
      return false;
    }
    up = snapped(up.normalized());
    Vec3 forward = Vec3::Zero();
    std::string from;
    if (!out_.upper_body_only) {
      for (int k = 0; k < 2; ++k) {
        const int ankle = legs_[k].back().joint;
        toes_[k] = child_towards(ankle, false);
        if (toes_[k] >= 0) forward += orthogonal(P(toes_[k]) - P(ankle), up);
      }
      if (forward.norm() > 0.02 * extent_) from = "toes";
      if (from.empty()) {
        forward = Vec3::Zero();
        for (int k = 0; k < 2; ++k) {
          const auto& leg = legs_[k];
          const int n = static_cast<int>(leg.size());
          const Vec3 knee = P(leg[n - 2].joint), hip = P(leg[n - 3].joint),
                     ankle = P(leg[n - 1].joint);
          forward += orthogonal(knee - 0.5 * (hip + ankle), up);
        }
        if (forward.norm() > 0.01 * extent_) from = "knees";
      }
    }
    if (from.empty()) {
      // The names' left: from the right arm (and leg) to the left one.
      Vec3 left = Vec3::Zero();
      auto add = [&](const std::vector<Kept>* chains) {
        const bool named_left_first = info_[chains[0].back().joint].side == Side::kLeft &&
                                      info_[chains[1].back().joint].side == Side::kRight;
        const bool named_right_first = info_[chains[0].back().joint].side == Side::kRight &&
                                       info_[chains[1].back().joint].side == Side::kLeft;
        const Vec3 d = P(chains[0].back().joint) - P(chains[1].back().joint);
        if (named_left_first) left += d;
        if (named_right_first) left -= d;
      };
      add(arms_);
      if (!out_.upper_body_only) add(legs_);
      left = orthogonal(left, up);
      if (left.norm() > 0.01 * extent_) {
        forward = left.normalized().cross(up);
        from = "names";
      }
    }
    if (from.empty()) {
      out_.problems.push_back(
          "cannot tell the body's front: no toes, straight knees and no side names");
      return false;
    }
    // Snapped onto an axis, forward may lean off an up that was not: square it again, so the
    // axis conversion is a rotation.
    forward = orthogonal(snapped(orthogonal(forward, up).normalized()), up).normalized();
    const Vec3 left = up.cross(forward).normalized();
    RestFrame& f = out_.frame;
    f.facing_from = from;
    f.axis_conversion.row(0) = left.transpose();
    f.axis_conversion.row(1) = up.transpose();
    f.axis_conversion.row(2) = forward.transpose();
    left_ = left;
    up_ = up;
    if (!out_.upper_body_only) {
      const Vec3 spine = P(head_) - P(pelvis_);
      const double angle = std::acos(std::clamp(spine.normalized().dot(up), -1.0, 1.0));
      if (!(spine.norm() > eps_) || angle > 50.0 * kPi / 180.0) {
        out_.problems.push_back("not a humanoid: the spine (" + s_.names[pelvis_] + " to " +
                                s_.names[head_] + ") lies " +
                                std::to_string(static_cast<int>(angle * 180.0 / kPi)) +
                                " degrees from the legs' upright (a quadruped?)");
        return false;
      }
    }
    return true;
  }

  void assign_sides() {
    auto geometric_left_first = [&](const std::vector<Kept>* chains) {
      return (P(chains[0].back().joint) - P(chains[1].back().joint)).dot(left_);
    };
    auto name_side = [&](const std::vector<Kept>& chain) { return info_[chain.back().joint].side; };
    const char* const parts[] = {"arms", "legs"};
    for (int limb = 0; limb < (out_.upper_body_only ? 1 : 2); ++limb) {
      std::vector<Kept>* chains = limb == 0 ? arms_ : legs_;
      const double d = geometric_left_first(chains);
      bool swap = false;
      if (std::abs(d) > eps_) {
        swap = d < 0;
      } else {
        swap = name_side(chains[0]) == Side::kRight;  // the rest pose cannot tell: the names
      }
      if (swap) {
        std::swap(chains[0], chains[1]);
        if (limb == 1) std::swap(toes_[0], toes_[1]);
      }
      if (name_side(chains[0]) == Side::kRight || name_side(chains[1]) == Side::kLeft)
        out_.warnings.push_back(
            std::string("the side names disagree with the rest pose: the ") + parts[limb] +
            " named left (" + s_.names[chains[1].back().joint] +
            ") are on the body's right (its left is up x forward, forward from the " +
            out_.frame.facing_from + "); mapped by the rest pose");
    }
    for (int k = 0; k < 2; ++k) {
      const std::string side = k == 0 ? "left_" : "right_";
      const auto& arm = arms_[k];
      const size_t n = arm.size();
      const bool collar = n >= 4;
      const std::string of =
          " of the " + std::to_string(collar ? 4 : 3) + " last bones from the chest to the hand";
      auto twists = [](const Kept& k2) { return k2.twists; };
      if (collar)
        set(J((side + "collar").c_str()), arm[n - 4].joint, 0.9, "the collar: first" + of,
            {BodyPart::kCollar, BodyPart::kShoulder}, twists(arm[n - 4]), "twist");
      set(J((side + "shoulder").c_str()), arm[n - 3].joint, 0.95,
          std::string("the upper arm: ") + (collar ? "second" : "first") + of +
              (collar ? "" : " (no collar)"),
          {BodyPart::kUpperArm, BodyPart::kShoulder}, twists(arm[n - 3]), "twist");
      set(J((side + "elbow").c_str()), arm[n - 2].joint, 0.95,
          std::string("the forearm: ") + (collar ? "third" : "second") + of, {BodyPart::kForearm},
          twists(arm[n - 2]), "twist");
      set(J((side + "wrist").c_str()), arm[n - 1].joint, 0.95,
          "named as the hand, at the end of the arm", {BodyPart::kHand});
      const int hand = child_towards(arm[n - 1].joint, true);
      if (hand >= 0)
        set(J((side + "hand").c_str()), hand, 0.8, "the hand's child towards the middle finger",
            {BodyPart::kFinger, BodyPart::kHand});
      if (out_.upper_body_only) continue;
      const auto& leg = legs_[k];
      const size_t m = leg.size();
      const std::string lof = " of the 3 last bones from the pelvis to the foot";
      set(J((side + "hip").c_str()), leg[m - 3].joint, 0.95, "the thigh: first" + lof,
          {BodyPart::kThigh}, twists(leg[m - 3]), "twist");
      set(J((side + "knee").c_str()), leg[m - 2].joint, 0.95, "the shin: second" + lof,
          {BodyPart::kShin}, twists(leg[m - 2]), "twist");
      set(J((side + "ankle").c_str()), leg[m - 1].joint, 0.95,
          "named as the foot, at the end of the leg", {BodyPart::kFoot});
      if (toes_[k] >= 0)
        set(J((side + "foot").c_str()), toes_[k], 0.85, "the foot's child towards the toes",
            {BodyPart::kToe});
    }
    if (out_.upper_body_only)
      out_.warnings.push_back(
          "no legs: an upper-body rig; the legs and the root's travel are "
          "not written");
  }

  // A joint drives one SMPL joint at most (tangled hierarchies: a hand hung below a foot).
  bool one_use_each() {
    std::vector<int> used(s_.size(), -1);
    for (int j = 0; j < kSmplJointCount; ++j) {
      std::vector<std::string> bones{out_.match.bones[j]};
      bones.insert(bones.end(), out_.match.chains[j].begin(), out_.match.chains[j].end());
      for (const auto& b : bones) {
        if (b.empty()) continue;
        const int at =
            static_cast<int>(std::find(s_.names.begin(), s_.names.end(), b) - s_.names.begin());
        if (used[at] >= 0) {
          out_.problems.push_back("the chains are tangled: " + b + " would drive both " +
                                  smpl_skeleton().names[used[at]] + " and " +
                                  smpl_skeleton().names[j]);
          return false;
        }
        used[at] = j;
      }
    }
    return true;
  }

  void score() {
    // Side names that contradict the side given lower the confidence.
    for (int j = 0; j < kSmplJointCount; ++j) {
      const int joint = joint_of_[j];
      if (joint < 0) continue;
      const std::string& smpl = smpl_skeleton().names[j];
      const Side want = smpl.rfind("left_", 0) == 0    ? Side::kLeft
                        : smpl.rfind("right_", 0) == 0 ? Side::kRight
                                                       : Side::kNone;
      const Side named_side = info_[joint].side;
      if (want != Side::kNone && named_side != Side::kNone && named_side != want) {
        out_.confidence[j] -= 0.3;
        out_.reasons[j] += "; named for the other side, placed by the rest pose";
      }
    }
    finish_frame(out_.frame, up_, P(head_), pelvis_,
                 out_.upper_body_only ? -1 : legs_[0].back().joint,
                 out_.upper_body_only ? -1 : legs_[1].back().joint);
    const int ls = joint_of_[J("left_shoulder")], le = joint_of_[J("left_elbow")];
    const int rs = joint_of_[J("right_shoulder")], re = joint_of_[J("right_elbow")];
    out_.frame.pose = arm_pose(P(le) - P(ls), P(re) - P(rs), up_);
  }

 public:
  // Height and unit of a skeleton whose up, head, pelvis and ankles are known.
  void finish_frame(RestFrame& f, const Vec3& up, const Vec3& head, int pelvis, int ankle_l,
                    int ankle_r) const {
    const auto smpl = smpl_skeleton().rest_positions();
    const Vec3 smpl_ankles = 0.5 * (smpl[J("left_ankle")] + smpl[J("right_ankle")]);
    double height, smpl_height;
    if (ankle_l >= 0) {
      height = (head - 0.5 * (P(ankle_l) + P(ankle_r))).dot(up);
      smpl_height = (smpl[J("head")] - smpl_ankles).y();
    } else {
      height = (head - P(pelvis)).dot(up);
      smpl_height = (smpl[J("head")] - smpl[J("pelvis")]).y();
    }
    f.height = height;
    if (!(height > 0.0)) return;
    const Unit* best = &kUnits[0];
    for (const auto& u : kUnits)
      if (std::abs(std::log(height * u.metres / smpl_height)) <
          std::abs(std::log(height * best->metres / smpl_height)))
        best = &u;
    f.unit_scale = best->metres;
    f.unit_label = best->label;
  }

  static std::string arm_pose(const Vec3& left_arm, const Vec3& right_arm, const Vec3& up) {
    double below = 0.0;
    for (const Vec3& d : {left_arm, right_arm})
      if (d.norm() > 0) below += -std::asin(std::clamp(d.normalized().dot(up), -1.0, 1.0)) / 2;
    const double degrees = below * 180.0 / kPi;
    return degrees < 20.0 ? "T-pose" : degrees < 70.0 ? "A-pose" : "arms down";
  }

  StructureMap out_;

 private:
  const SkeletonInput& s_;
  std::string what_;
  std::vector<std::vector<int>> children_;
  std::vector<int> depth_, order_;
  std::vector<BoneName> info_;
  std::vector<bool> helper_;
  double extent_ = 0.0, eps_ = 1e-9;
  std::array<int, 2> hands_{-1, -1}, feet_{-1, -1}, toes_{-1, -1};
  int head_ = -1, chest_ = -1, pelvis_ = -1;
  std::vector<Kept> arms_[2], legs_[2];
  std::vector<int> joint_of_;
  Vec3 left_ = Vec3::UnitX(), up_ = Vec3::UnitY();
};

}  // namespace

void SkeletonInput::validate(const std::string& what) const {
  const size_t n = names.size();
  if (parents.size() != n || rest_positions.size() != n)
    throw Error(what + ": " + std::to_string(n) + " joint names but " +
                std::to_string(parents.size()) + " parents and " +
                std::to_string(rest_positions.size()) + " rest positions");
  std::set<std::string> seen;
  for (size_t j = 0; j < n; ++j) {
    if (names[j].empty()) throw Error(what + ": joint " + std::to_string(j) + " has no name");
    if (!seen.insert(names[j]).second)
      throw Error(what + ": the joint name '" + names[j] + "' is used twice");
    if (parents[j] < -1 || parents[j] >= static_cast<int>(n))
      throw Error(what + ": joint '" + names[j] + "' has parent " + std::to_string(parents[j]) +
                  ", expected -1 or a joint index below " + std::to_string(n));
    if (!rest_positions[j].allFinite())
      throw Error(what + ": joint '" + names[j] + "' has a rest position that is not finite");
  }
  // No cycles: every chain of parents reaches a root within n steps.
  std::vector<int> state(n, 0);  // 0 unknown, 1 on the current walk, 2 reaches a root
  for (size_t start = 0; start < n; ++start) {
    std::vector<int> walk;
    int j = static_cast<int>(start);
    while (j >= 0 && state[j] == 0) {
      state[j] = 1;
      walk.push_back(j);
      j = parents[j];
    }
    if (j >= 0 && state[j] == 1)
      throw Error(what + ": joint '" + names[j] +
                  "' is its own ancestor (the parents form a "
                  "cycle)");
    for (int w : walk) state[w] = 2;
  }
}

const std::vector<std::string>& required_smpl_joints() {
  static const std::vector<std::string> required = {
      "pelvis",         "spine3",     "head",        "left_hip",    "right_hip",
      "left_knee",      "right_knee", "left_ankle",  "right_ankle", "left_shoulder",
      "right_shoulder", "left_elbow", "right_elbow", "left_wrist",  "right_wrist"};
  return required;
}

bool is_leg_joint(const std::string& j) {
  for (const char* part : {"_hip", "_knee", "_ankle", "_foot"})
    if (j.size() > std::string(part).size() && j.find(part) != std::string::npos &&
        (j.rfind("left", 0) == 0 || j.rfind("right", 0) == 0))
      return true;
  return false;
}

StructureMap map_by_structure(const SkeletonInput& skeleton, const std::string& what) {
  skeleton.validate(what);
  Structure s(skeleton, what);
  return s.run();
}

RestFrame rest_frame_of(const SkeletonInput& skeleton, const std::vector<std::string>& bones,
                        const std::string& what) {
  skeleton.validate(what);
  auto at = [&](const char* smpl) -> int {
    const std::string& b = bones[J(smpl)];
    if (b.empty()) return -1;
    for (int k = 0; k < skeleton.size(); ++k)
      if (skeleton.names[k] == b) return k;
    throw Error(what + ": the map names '" + b + "' for " + smpl +
                ", which the skeleton does not have");
  };
  const auto& P = skeleton.rest_positions;
  const int pelvis = at("pelvis"), head = at("head");
  const int ankles[2] = {at("left_ankle"), at("right_ankle")};
  const int toes[2] = {at("left_foot"), at("right_foot")};
  const int shoulders[2] = {at("left_shoulder"), at("right_shoulder")};
  const int elbows[2] = {at("left_elbow"), at("right_elbow")};
  if (pelvis < 0 || head < 0) throw Error(what + ": the map must name the pelvis and the head");
  const bool legs = ankles[0] >= 0 && ankles[1] >= 0;
  Vec3 up =
      legs ? Vec3(P[pelvis] - 0.5 * (P[ankles[0]] + P[ankles[1]])) : Vec3(P[head] - P[pelvis]);
  if (!(up.norm() > 0)) throw Error(what + ": the mapped joints do not tell which way is up");
  up = snapped(up.normalized());
  // Left from the mapped sides: the map's left is the body's left.
  Vec3 left = Vec3::Zero();
  for (const int* pair : {shoulders, ankles, toes})
    if (pair[0] >= 0 && pair[1] >= 0) left += P[pair[0]] - P[pair[1]];
  left -= left.dot(up) * up;
  if (!(left.norm() > 0)) throw Error(what + ": the mapped joints do not tell left from right");
  Vec3 forward = snapped(left.normalized().cross(up));
  forward = (forward - forward.dot(up) * up).normalized();  // a rotation, as above
  left = up.cross(forward).normalized();
  RestFrame f;
  f.facing_from = "names";
  f.axis_conversion.row(0) = left.transpose();
  f.axis_conversion.row(1) = up.transpose();
  f.axis_conversion.row(2) = forward.transpose();
  SkeletonInput copy = skeleton;
  Structure s(copy, what);
  s.finish_frame(f, up, P[head], pelvis, legs ? ankles[0] : -1, legs ? ankles[1] : -1);
  if (shoulders[0] >= 0 && shoulders[1] >= 0 && elbows[0] >= 0 && elbows[1] >= 0)
    f.pose =
        Structure::arm_pose(P[elbows[0]] - P[shoulders[0]], P[elbows[1]] - P[shoulders[1]], up);
  return f;
}

}  // namespace dancelm
