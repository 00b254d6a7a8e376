# State of one TCP link between the bridge and a robot (or the stub).
std_msgs/Header header
string body                  # drone, g1, g2, jammer
string peer                  # host:port
bool connected
uint32 reconnects            # successful connections after the first
uint32 frames_sent
uint32 send_failures
float64 backoff              # s until the next connection attempt when disconnected
bool signing                 # frames signed and checked (the bridge has a ~key_file)
uint32 refused               # handshakes refused: the robot's CHALLENGE failed the check (another key)
uint32 no_challenge          # signed connections whose robot sent no CHALLENGE (no key, or an old driver)
