"""Games: rooms, rules and the robot-ball hardware of boccia."""
