# State of the simulated task / episode (published by the simulation bridge).
uint8 EPISODE_IDLE=0
uint8 EPISODE_RUNNING=1
uint8 EPISODE_SUCCEEDED=2
uint8 EPISODE_STOPPED=3

std_msgs/Header header
string task            # relocate, flip_mug, open_door, handover, ...
uint32 episode         # counts up on every start
uint8 episode_state
bool success           # the task's success test holds right now
float32 progress       # 0..1, task-specific progress measure
float64 elapsed        # seconds since the episode started
string detail          # human-readable detail ("object 3.1 cm from target")
