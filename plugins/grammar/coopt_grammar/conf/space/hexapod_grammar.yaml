name: hexapod_grammar
grammar: hexapod
max_nodes: null
default: [hexapod,
  small_body, two_link_limb, big_limb, second_limb, big_limb, "LIMB_JOINT:LIMB_KNEE_JOINT", "SHOULDER_JOINT:SHOULDER_YAW_JOINT",
  small_body, two_link_limb, big_limb, second_limb, big_limb, "LIMB_JOINT:LIMB_KNEE_JOINT", "SHOULDER_JOINT:SHOULDER_YAW_JOINT",
  small_body, two_link_limb, big_limb, second_limb, big_limb, "LIMB_JOINT:LIMB_KNEE_JOINT", "SHOULDER_JOINT:SHOULDER_YAW_JOINT",
  "BODY_JOINT:BODY_SPHERE_JOINT", "BODY_JOINT:BODY_SPHERE_JOINT"]
density: 1000.0
friction: 1.5
min_height: 0.08
