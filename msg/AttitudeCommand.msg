# Attitude set-point of the drone, the input u_A = [phi, theta] of (12b).
# Angles are in the FL-AIR frame {F} of the paper (x^F = y world, y^F = x world),
# as the FL-AIR inner loop takes them: (5) gives ddx^F = -g theta, ddy^F = g phi.
std_msgs/Header header
float64 roll     # phi, rad
float64 pitch    # theta, rad
