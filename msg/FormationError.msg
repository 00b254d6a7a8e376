# The six formation errors of (9)-(11), in the order of the settling criterion (33),
# with the distances the monitor watches. Metres.
std_msgs/Header header
float64 e_ax       # x^F_A - y^d_A (9)
float64 e_ay       # y^F_A - x^d_A (9)
float64 e_da1x     # Delta_A1,x - Delta^d_A1,x (10)
float64 e_da1y     # Delta_A1,y - Delta^d_A1,y (10)
float64 e_d12x     # Delta_12,x - Delta^d_12,x (11)
float64 e_d12y     # Delta_12,y - Delta^d_12,y (11)
float64 center_distance_12   # distance between the centres of rotation of G1 and G2
bool collision               # center_distance_12 <= 2 d_Safe
float64 t_bar                # s from the first sample: start of the current settled stretch (33); NaN while not settled
float64 held_for             # s the formation has held so far (0 while not settled)
