// Node: a node type's static descriptor, its compile-time binding and its per-frame evaluation.
#pragma once

#include <cassert>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ikg/graph/diagnostics.h"
#include "ikg/graph/graph_pose.h"
#include "ikg/graph/pin.h"
#include "ikg/runtime/clip.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg {

class Ground;

// Everything the graph file, the palette (`ikgraph graph nodes`) and the compiler know about a node
// type, declared once per type (a static in the node's .cpp, returned by T::descriptor()).
struct NodeDescriptor {
  std::string type;              // PascalCase, unique in a registry: "SampleClip", "TwoBoneIK"
  std::string category;          // palette grouping: "Pose", "Math", "Constant", "IK"
  std::string doc;               // one line
  std::vector<PinDesc> inputs;   // per-frame values: constants in the file, or links
  std::vector<PinDesc> outputs;  // the first is what a bare link "@id" means
  std::vector<PinDesc> params;   // compile-time constants: clip names, bones, modes

  // The rules: type is a PascalCase identifier; pin and parameter names are snake_case and unique
  // across inputs and parameters, and among outputs; "type" and "doc" are not pin names; a default
  // holds its pin's type (Bone and Enum defaults as names, an Enum default among enum_values) and
  // lies in [min, max]; pose inputs have no default; String only as a parameter; Pose never as a
  // parameter; in_place_of names a pose input and sits on a pose output.
  Status validate() const;

  // Index of the named pin, or -1.
  int find_input(std::string_view name) const;
  int find_output(std::string_view name) const;
  int find_param(std::string_view name) const;
};

// The time of one frame, from the caller (the baker, a game loop, a test).
struct FrameContext {
  float time = 0.0f;       // seconds since the graph started playing
  float dt = 0.0f;         // seconds since the previous frame; 0 on the first frame
  std::int64_t frame = 0;  // index of this frame; 0 on the first
  // The graph's output of the previous frame (the baker passes it back), for temporal terms;
  // nullptr on the first frame or when the caller does not keep it.
  const Pose* previous = nullptr;
};

// The per-frame values of one graph instance: one flat buffer per storage class, indexed by the
// slots bound at compile. Constants are written once when the instance is made.
struct ValueStore {
  std::vector<float> floats;
  std::vector<std::int32_t> ints;  // Int, Bool (0/1), Bone (joint index), Enum (value index)
  std::vector<Vec3> vec3s;
  std::vector<Quat> quats;
  std::vector<Transform> transforms;
  std::vector<GraphPose> poses;
};

// Per-instance state of a node (a SamplingCache, previous-frame values, a solver's warm start).
// Node objects are immutable after compile; this is where what changes from frame to frame lives,
// so one compiled graph drives any number of instances (characters).
struct NodeState {
  virtual ~NodeState() = default;
};

class PoseEdit;

// What a node sees during a frame: its pins' values, the frame time, the skeleton.
class EvalContext {
 public:
  EvalContext(const FrameContext& frame, const Skeleton& skeleton, ValueStore& values,
              PoseEdit& edit)
      : frame_(&frame), skeleton_(&skeleton), values_(&values), edit_(&edit) {}

  const FrameContext& frame() const { return *frame_; }
  const Skeleton& skeleton() const { return *skeleton_; }

  // The value of an input: a const reference into the value buffer (a bool by value).
  template <PinType T>
  decltype(auto) in(Input<T> pin) const {
    static_assert(T != PinType::pose && T != PinType::string, "poses: pose(); strings: params");
    assert(pin.slot >= 0);
    const ValueStore& v = *values_;
    if constexpr (T == PinType::float_)
      return (v.floats[pin.slot]);
    else if constexpr (T == PinType::bool_)
      return v.ints[pin.slot] != 0;
    else if constexpr (T == PinType::int_ || T == PinType::bone || T == PinType::enum_)
      return (v.ints[pin.slot]);
    else if constexpr (T == PinType::vec3)
      return (v.vec3s[pin.slot]);
    else if constexpr (T == PinType::quat)
      return (v.quats[pin.slot]);
    else
      return (v.transforms[pin.slot]);
  }

  template <PinType T>
  void set(Output<T> pin, const PinValueOf<T>& value) {
    static_assert(T != PinType::pose && T != PinType::string, "poses: pose(); strings: params");
    assert(pin.slot >= 0);
    if constexpr (T == PinType::float_)
      values_->floats[pin.slot] = value;
    else if constexpr (T == PinType::bool_)
      values_->ints[pin.slot] = value ? 1 : 0;
    else if constexpr (T == PinType::int_ || T == PinType::bone || T == PinType::enum_)
      values_->ints[pin.slot] = value;
    else if constexpr (T == PinType::vec3)
      values_->vec3s[pin.slot] = value;
    else if constexpr (T == PinType::quat)
      values_->quats[pin.slot] = value;
    else
      values_->transforms[pin.slot] = value;
  }

  // An input pose is mutable only so that reading its model space can bring it up to date; a node
  // must not change an input pose's local transforms (it may be its own output: in_place_of).
  GraphPose& pose(Input<PinType::pose> pin) { return values_->poses[pin.slot]; }
  GraphPose& pose(Output<PinType::pose> pin) { return values_->poses[pin.slot]; }

  // The node lets its input through this frame; `reason` is a static string for the report.
  void pass_through(const char* reason) {
    passed_through_ = true;
    reason_ = reason;
  }

  // Scratch for skeletal controls: which joints a solve changed and their values before.
  PoseEdit& edit() { return *edit_; }

  // For the evaluator: clears and reads the current node's pass-through flag.
  void begin_node() { passed_through_ = false; }
  bool passed_through() const { return passed_through_; }
  const char* reason() const { return reason_; }

 private:
  const FrameContext* frame_;
  const Skeleton* skeleton_;
  ValueStore* values_;
  PoseEdit* edit_;
  bool passed_through_ = false;
  const char* reason_ = nullptr;
};

// What a node sees at compile: its bound fields, the skeleton and clips, and a place to report
// errors. Implemented by the compiler; string lookups happen here, never during a frame.
class NodeCompileContext {
 public:
  virtual ~NodeCompileContext() = default;

  virtual const Skeleton& skeleton() const = 0;
  virtual std::span<const Clip> clips() const = 0;
  // CompileTarget::main_clip: the clip being baked, or nullptr when the target has no clips.
  virtual const Clip* main_clip() const = 0;
  virtual std::string_view node_id() const = 0;

  // The slot of a declared pin; the type must match the descriptor's (an assert: a programming
  // error in the node, not a user error).
  template <PinType T>
  Input<T> input(std::string_view name) {
    return Input<T>{input_slot(name, T)};
  }
  template <PinType T>
  Output<T> output(std::string_view name) {
    return Output<T>{output_slot(name, T)};
  }
  // A parameter's value: the file's constant or the default. Bone parameters give the joint index
  // (-1 when optional and unset, or when the bone was missing — already reported); Enum parameters
  // the value's index.
  template <PinType T>
  PinValueOf<T> param(std::string_view name) const {
    static_assert(T != PinType::pose && T != PinType::list, "lists: records()");
    return std::get<PinValueOf<T>>(param_value(name, T));
  }
  // The records of a List parameter, bound, in file order; empty when the file gives none.
  virtual std::span<const Record> records(std::string_view list) const = 0;
  // Whether an input is linked to another node's output (false: it holds a constant).
  virtual bool linked(std::string_view input) const = 0;
  // Whether the file gives the input (a link or a constant) rather than leaving its default.
  virtual bool given(std::string_view input) const = 0;
  // An unlinked input's constant (bound: Bone and Enum as indices); nullptr when linked.
  virtual const PinValue* constant(std::string_view input) const = 0;
  // Whether the file gives the parameter rather than leaving its default (for parameters that
  // override values from elsewhere, such as a heightfield file's placement).
  virtual bool param_given(std::string_view param) const = 0;
  // A path written in the graph file, made usable: relative paths are relative to the graph file's
  // folder (GraphFile::folder), or to the current folder for in-memory graphs; absolute paths and
  // empty strings come back unchanged.
  virtual std::filesystem::path resolve(std::string_view path) const = 0;

  // Reports "FILE: nodes.ID.FIELD: MESSAGE" (just "nodes.ID" when field is empty).
  virtual void error(std::string_view field, std::string_view message) = 0;

  // What reaches the Pose input `input` over the whole clip being baked, as a clip bound to the
  // skeleton: the nodes before this one, baked at the frames the graph will be (CompileTarget::fps,
  // else the clip's key rate), as LINEAR keys. For nodes that plan from the pose they receive
  // rather than from the source clip (FootPlant's `plan_from: incoming`). Computed once per input
  // and kept as long as the compiled graph.
  // nullptr, after reporting why on `field`, when there is no clip being baked, it is too long to
  // bake at that rate (bake_too_large) or the nodes before this one do not compile; nullptr without
  // a message when the graph's links are already broken.
  virtual const Clip* incoming_clip(std::string_view input, std::string_view field) = 0;

  // The usual bone-chain rule of IK nodes: `ancestor` must be `joint` itself or above it. Reports
  // on `joint_field` naming both bones and returns false when broken. Unbound bones (-1) pass,
  // their error is already reported.
  bool check_ancestor(std::string_view ancestor_field, int ancestor, std::string_view joint_field,
                      int joint, bool allow_same = false);

 protected:
  virtual std::int32_t input_slot(std::string_view name, PinType type) = 0;
  virtual std::int32_t output_slot(std::string_view name, PinType type) = 0;
  virtual const PinValue& param_value(std::string_view name, PinType type) const = 0;
};

// A node of a compiled graph. Created by its type's factory once per graph node and compiled once;
// it keeps only what compile bound (slots, joint indices, parameters), never frame-to-frame state,
// which goes into its NodeState.
class Node {
 public:
  virtual ~Node() = default;

  // Binds pins and parameters, validates bones and chains; reports user errors through ctx.
  virtual void compile(NodeCompileContext& ctx) = 0;

  // A fresh per-instance state, or nullptr when the node needs none. Called when an instance is
  // made or reset, never during a frame.
  virtual std::unique_ptr<NodeState> make_state(const Skeleton& skeleton) const {
    (void)skeleton;
    return nullptr;
  }

  // One frame: read inputs, write outputs. Allocates nothing, throws nothing; a frame the node
  // cannot do is a pass-through with a reason (ctx.pass_through()).
  virtual void evaluate(EvalContext& ctx, NodeState* state) const noexcept = 0;

  // Whether the node's output travels where its input loops: it turns an in-place clip into root
  // motion. The baker then keeps the graph's last frame instead of closing the loop seam (bake()).
  virtual bool travels() const { return false; }

  // The ground the node stands feet on (a Ground or FootPlant node's plane or heightfield, as
  // compiled), or nullptr. Reports measure foot heights against it; it lives as long as the node.
  virtual const Ground* ground() const { return nullptr; }
};

// Creates an uncompiled node of one type; a plain function pointer so that plugins can hand
// factories across a C entry point.
using NodeFactory = std::unique_ptr<Node> (*)();

}  // namespace ikg
