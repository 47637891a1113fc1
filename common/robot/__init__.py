"""The robot side of the hardware interface: NAO facts, kinematics, leg IK, arm motions."""
