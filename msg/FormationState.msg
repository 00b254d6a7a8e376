# The start supervisor's word, latched on /formation/state (station/start.py).
# No agent moves before start_time; after an emergency stop (STOPPED) the robots stand
# still and the drone hovers until a start resumes the run at resume_time.
uint8 WAITING=0
uint8 RUNNING=1
uint8 STOPPED=2
Header header
uint8 state
time start_time      # t = 0 of t-bar: the one start time of every agent (0 before it)
time resume_time     # when the agents move again after the latest start or resume
string reason        # why the state is what it is
string[] not_ready   # what holds the start back: agents' names, "recorder"
