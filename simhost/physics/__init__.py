"""The shared MuJoCo world: its model, where things stand at the start, what its sensors
read, and the physics that plays both robots' hardware."""
