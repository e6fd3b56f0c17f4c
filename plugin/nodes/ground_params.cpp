// Ground parameters: declarations and binding (params -> ikg::Ground), shared by the ground nodes.
#include "ground_params.h"

#include <filesystem>
#include <limits>
#include <optional>

#include "ikg/runtime/exr.h"
#include "node_util.h"

namespace ikg::ik::nodes {
namespace {

enum GroundKind : std::int32_t { plane_kind = 0, heightfield_kind = 1 };

std::string named(std::string_view prefix, std::string_view name) {
  std::string s(prefix);
  s.append(name);
  return s;
}

PinDesc placement(std::string_view prefix, std::string_view name, float min, const char* units,
                  const char* doc) {
  return {.name = named(prefix, name),
          .type = PinType::float_,
          .default_value = 0.0f,
          .min = min,
          .units = units,
          .doc = doc};
}

}  // namespace

std::vector<PinDesc> ground_params(std::string_view prefix) {
  // The placement overrides default to "not given" (param_given), so their default values are only
  // what the palette shows; sizes must be positive lengths when given.
  constexpr float min_size = 1e-4f;
  std::vector<PinDesc> p{
      {.name = "ground",
       .type = PinType::enum_,
       .default_value = std::string("plane"),
       .doc = "the ground: a plane (height, normal) or an OpenEXR heightfield",
       .enum_values = {"plane", "heightfield"}},
      {.name = named(prefix, "height"),
       .type = PinType::float_,
       .default_value = 0.0f,
       .units = model_length_units,
       .doc = "plane: the points p with dot(normal, p) = height (normal normalised)"},
      {.name = named(prefix, "normal"),
       .type = PinType::vec3,
       .default_value = Vec3(Vec3::UnitY()),
       .doc = "plane: its upward normal, any length, y > 0"},
      {.name = named(prefix, "heightfield"),
       .type = PinType::string,
       .default_value = std::string(),
       .doc = "heightfield: an .exr file (one float channel), relative to the graph file's folder"},
      placement(prefix, "origin_x", -std::numeric_limits<float>::infinity(), model_length_units,
                "heightfield: x of texel (0, 0)'s centre; overrides the file's attribute"),
      placement(prefix, "origin_z", -std::numeric_limits<float>::infinity(), model_length_units,
                "heightfield: z of texel (0, 0)'s centre; overrides the file's attribute"),
      placement(prefix, "size_x", min_size, model_length_units,
                "heightfield: x from the first to the last texel centre; overrides the file's"),
      placement(prefix, "size_z", min_size, model_length_units,
                "heightfield: z from the first to the last texel centre; overrides the file's"),
      placement(prefix, "height_scale", -std::numeric_limits<float>::infinity(), model_length_units,
                "heightfield: model units per texel unit; overrides the file's attribute"),
      placement(prefix, "height_offset", -std::numeric_limits<float>::infinity(),
                model_length_units,
                "heightfield: the height of a texel holding 0; overrides the file's attribute"),
  };
  // Defaults inside their own ranges (the descriptor rules); the palette shows them.
  p[6].default_value = min_size;
  p[7].default_value = min_size;
  p[8].default_value = 1.0f;
  return p;
}

void append_ground_params(std::vector<PinDesc>& params, std::string_view prefix) {
  for (PinDesc& p : ground_params(prefix)) params.push_back(std::move(p));
}

Result<Ground> compile_ground(NodeCompileContext& ctx, std::string_view prefix) {
  std::optional<Error> first;
  auto report = [&](const std::string& field, const std::string& message) {
    ctx.error(field, message);
    if (!first) first = Error{field + ": " + message};
  };
  const std::string height = named(prefix, "height"), normal = named(prefix, "normal"),
                    heightfield = named(prefix, "heightfield");
  const char* overrides[6] = {"origin_x", "origin_z",     "size_x",
                              "size_z",   "height_scale", "height_offset"};
  const std::int32_t kind = ctx.param<PinType::enum_>("ground");

  if (kind == plane_kind) {
    // Heightfield settings on a plane are a mistake (a forgotten "ground": "heightfield"), not
    // something to ignore silently.
    if (ctx.param_given(heightfield))
      report(heightfield,
             "ground is \"plane\": set \"ground\": \"heightfield\" to use a heightfield");
    for (const char* o : overrides)
      if (ctx.param_given(named(prefix, o)))
        report(named(prefix, o), "only for \"ground\": \"heightfield\" (ground is \"plane\")");
    const Vec3 n = ctx.param<PinType::vec3>(normal);
    if (Status s = Ground::check_plane_normal(n); !s) report(normal, s.error().message);
    if (first) return *first;
    return Ground::plane(ctx.param<PinType::float_>(height), n);
  }

  for (const std::string& plane_only : {height, normal})
    if (ctx.param_given(plane_only))
      report(plane_only, "only for \"ground\": \"plane\" (ground is \"heightfield\")");
  const std::string written = ctx.param<PinType::string>(heightfield);
  if (written.empty()) {
    report(heightfield, "ground is \"heightfield\": name the .exr file");
    return *first;
  }
  Result<Heightfield> field = read_heightfield(ctx.resolve(written));
  if (!field) {
    report(heightfield, field.error().message);
    return *first;
  }
  auto given = [&](const char* o) { return ctx.param_given(named(prefix, o)); };
  auto value = [&](const char* o) { return ctx.param<PinType::float_>(named(prefix, o)); };
  if (given("origin_x")) field->origin.x() = value("origin_x");
  if (given("origin_z")) field->origin.y() = value("origin_z");
  if (given("size_x")) field->size.x() = value("size_x");
  if (given("size_z")) field->size.y() = value("size_z");
  if (given("height_scale")) field->scale = value("height_scale");
  if (given("height_offset")) field->offset = value("height_offset");
  Result<Ground> ground = Ground::heightfield(std::move(*field));
  if (!ground) report(heightfield, ctx.resolve(written).string() + ": " + ground.error().message);
  if (first) return *first;
  return ground;
}

}  // namespace ikg::ik::nodes
