// register_ik_nodes: the IK plugin's node types, for static embedding and for the module.
#include "ikg/ik/nodes.h"

namespace ikg::ik {
namespace nodes {
Status register_two_bone_ik(NodeRegistry& registry);
Status register_fabrik(NodeRegistry& registry);
Status register_ccd(NodeRegistry& registry);
Status register_full_body_ik(NodeRegistry& registry);
Status register_ground(NodeRegistry& registry);
Status register_foot_contacts(NodeRegistry& registry);
Status register_foot_plant(NodeRegistry& registry);
}  // namespace nodes

Status register_ik_nodes(NodeRegistry& registry) {
  // In the order of ik.plugin.json's NodeTypes, which is the palette's order.
  for (Status (*add)(NodeRegistry&) :
       {&nodes::register_two_bone_ik, &nodes::register_fabrik, &nodes::register_ccd,
        &nodes::register_full_body_ik, &nodes::register_ground, &nodes::register_foot_contacts,
        &nodes::register_foot_plant}) {
    if (Status s = add(registry); !s) return s;
  }
  return Ok{};
}

}  // namespace ikg::ik
