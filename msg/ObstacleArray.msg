# Obstacles the ground controllers avoid with the APF (26)-(28): static cones from the
# scenario and dynamic bodies (the jammer) from mocap. World frame, metres.
std_msgs/Header header
geometry_msgs/Point[] positions
float64[] radii              # physical radius of each obstacle (0 for a point)
bool[] dynamic               # true for a body tracked by mocap
