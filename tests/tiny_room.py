"""A tiny template room in MJCF for the physics tests: a 4 m x 5 m floor inside four walls,
the agent capsule on its planar joints with velocity actuators, and a mocap human."""

from gesjax.scenes.mjcf import agent_body_lines

WALL_X = 2.0          # inner face of the east wall (the west one is at -WALL_X)


def room_xml(name: str, head: str, furniture: str, human: str, human_pos: str = "0 0 0",
             agent_contype: int = 3, agent_conaffinity: int = 0) -> str:
    """The room's MJCF. ``head``: what comes before the world body (options, defaults);
    ``furniture``: world geoms beside the floor and walls; ``human``: the human body's geoms."""
    agent = "\n".join(agent_body_lines(f'mass="40" contype="{agent_contype}" '
                                        f'conaffinity="{agent_conaffinity}"'))
    return f"""
<mujoco model="{name}">
  {head}
  <worldbody>
    <geom name="floor" type="box" pos="0 0 -0.05" size="3 3 0.05" conaffinity="0"/>
    <geom name="wall_e" type="box" pos="{WALL_X + 0.05} 0 1.3" size="0.05 2.5 1.3"/>
    <geom name="wall_w" type="box" pos="-{WALL_X + 0.05} 0 1.3" size="0.05 2.5 1.3"/>
    <geom name="wall_n" type="box" pos="0 2.55 1.3" size="2.1 0.05 1.3"/>
    <geom name="wall_s" type="box" pos="0 -2.55 1.3" size="2.1 0.05 1.3"/>
    {furniture}
{agent}
    <body name="human" mocap="true" pos="{human_pos}">
      {human}
    </body>
  </worldbody>
  <actuator>
    <velocity name="agent_vx" joint="agent_x" kv="400"/>
    <velocity name="agent_vy" joint="agent_y" kv="400"/>
    <velocity name="agent_wz" joint="agent_yaw" kv="40"/>
  </actuator>
</mujoco>
"""
