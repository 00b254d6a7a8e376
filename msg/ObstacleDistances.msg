# Each ground robot's distance to each obstacle of /obstacles, from the formation monitor.
# Row-major: distances[i * len(obstacles) + j] is from robots[i]'s centre of rotation to
# obstacles[j]'s centre. World frame, metres.
std_msgs/Header header
string[] robots                  # g1, g2
geometry_msgs/Point[] obstacles  # as on /obstacles
float64[] radii                  # as on /obstacles
float64[] distances
float64 min_clearance            # min over pairs of distance - radius - d_Safe (< 0: too close); inf without obstacles
