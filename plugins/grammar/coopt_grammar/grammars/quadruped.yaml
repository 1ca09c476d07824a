# The quadruped graph grammar of N-LIMB (the hexapod grammar without its three-body START rule) (thesis chapter 4; shared/specs/hexapod_grammar.md).
# Units: metres, degrees, kg/m^3.
#
# Terminal node attributes (read by coopt_grammar.articulated):
#   capsules: [[x1, y1, z1, x2, y2, z2, radius], ...] in the link frame
#   sockets:  named points where child links attach (link frame)
# Terminal edge attributes:
#   socket:  which socket of the parent the child attaches to
#   rotate:  [[axis, degrees], ...] fixed rotation of the child frame (applied in order, intrinsic)
#   hinges:  [[axis, lower, upper], ...] one hinge each, about axes of the child frame
#   actuator: damping, armature, stiffness, gear (per hinge)
name: quadruped
description: Quadrupeds (two body parts) with one- or two-link legs and mirrored left/right limbs.
definitions:
  small: &small {damping: 1.0, armature: 0.005, stiffness: 2.0, gear: 22.5}
  medium: &medium {damping: 3.0, armature: 0.01, stiffness: 6.0, gear: 45.0}
  medium_power: &medium_power {damping: 3.0, armature: 0.01, stiffness: 12.0, gear: 90.0}
  shoulder_frame: &shoulder_frame [[z, 90], [y, -90]]
symbols:
  nonterminal_nodes: [START, BODY_PART, FIRST_LIMB_PART, SECOND_LIMB_PART, LIMB_PART]
  nonterminal_edges: [BODY_JOINT, SHOULDER_JOINT, LIMB_JOINT]
  terminal_nodes:
    BIG_BODY_LINK:
      role: body
      capsules: [[-0.40, 0, 0, 0, 0, 0, 0.045], [-0.2, -0.2, 0, -0.2, 0.2, 0, 0.035]]
      sockets: {body: [-0.40, 0, 0], shoulder: [-0.2, -0.2, 0]}
    SMALL_BODY_LINK:
      role: body
      capsules: [[-0.30, 0, 0, 0, 0, 0, 0.045], [-0.15, -0.2, 0, -0.15, 0.2, 0, 0.035]]
      sockets: {body: [-0.30, 0, 0], shoulder: [-0.15, -0.2, 0]}
    BIG_LIMB_LINK:
      role: limb
      capsules: [[-0.20, 0, 0, 0, 0, 0, 0.035]]
      sockets: {limb: [-0.20, 0, 0]}
    SMALL_LIMB_LINK:
      role: limb
      capsules: [[-0.15, 0, 0, 0, 0, 0, 0.035]]
      sockets: {limb: [-0.15, 0, 0]}
  terminal_edges:
    BODY_ROLL_JOINT: {socket: body, actuator: *medium_power, hinges: [[x, -90, 90]]}
    BODY_PITCH_JOINT: {socket: body, actuator: *medium_power, hinges: [[y, -90, 90]]}
    BODY_YAW_JOINT: {socket: body, actuator: *medium_power, hinges: [[z, -90, 90]]}
    BODY_SPHERE_JOINT: {socket: body, actuator: *medium, hinges: [[x, -60, 60], [y, -60, 60], [z, -60, 60]]}
    SHOULDER_SPHERE_JOINT:
      {socket: shoulder, rotate: *shoulder_frame, actuator: *small, hinges: [[x, -45, 45], [y, -60, 60], [z, -60, 60]]}
    SHOULDER_YAW_JOINT: {socket: shoulder, rotate: *shoulder_frame, actuator: *medium, hinges: [[z, -90, 90]]}
    LIMB_PITCH_JOINT: {socket: limb, actuator: *small, hinges: [[y, -90, 90]]}
    LIMB_ELBOW_JOINT: {socket: limb, actuator: *small, hinges: [[z, -180, 0]]}
    LIMB_KNEE_JOINT: {socket: limb, actuator: *small, hinges: [[z, 0, 180]]}
    LIMB_YAW_JOINT: {socket: limb, actuator: *small, hinges: [[z, -90, 90]]}
start: START
rules:
  - name: quadruped
    lhs: START
    nodes: {front: BODY_PART, back: BODY_PART}
    edges: [[front, BODY_JOINT, back]]
  - name: big_body
    lhs: BODY_PART
    nodes: {body: BIG_BODY_LINK, limb: FIRST_LIMB_PART}
    edges: [[body, SHOULDER_JOINT, limb, mirror]]
  - name: small_body
    lhs: BODY_PART
    nodes: {body: SMALL_BODY_LINK, limb: FIRST_LIMB_PART}
    edges: [[body, SHOULDER_JOINT, limb, mirror]]
  - name: two_link_limb
    lhs: FIRST_LIMB_PART
    nodes: {upper: LIMB_PART, lower: SECOND_LIMB_PART}
    edges: [[upper, LIMB_JOINT, lower]]
  - name: one_link_limb
    lhs: FIRST_LIMB_PART
    nodes: {upper: LIMB_PART}
  - name: second_limb
    lhs: SECOND_LIMB_PART
    nodes: {link: LIMB_PART}
  - {name: big_limb, lhs: LIMB_PART, nodes: {link: BIG_LIMB_LINK}}
  - {name: small_limb, lhs: LIMB_PART, nodes: {link: SMALL_LIMB_LINK}}
  - {lhs: BODY_JOINT, choices: [BODY_ROLL_JOINT, BODY_PITCH_JOINT, BODY_YAW_JOINT, BODY_SPHERE_JOINT]}
  - {lhs: SHOULDER_JOINT, choices: [SHOULDER_SPHERE_JOINT, SHOULDER_YAW_JOINT]}
  - {lhs: LIMB_JOINT, choices: [LIMB_PITCH_JOINT, LIMB_ELBOW_JOINT, LIMB_KNEE_JOINT, LIMB_YAW_JOINT]}
