# The planner's answer to one obstacle observation, on /swarm/planner_sync (reliable), for the
# lockstep world: it does not advance past an observation before the answer, nor past a pending
# replan's effective time before that plan is out.

std_msgs/Header header                   # stamp: the ObstacleSet stamp this answers
uint32 plan_id                           # the latest plan published (0 = the first)
bool replan_pending                      # a replan was decided and is being computed
uint32 pending_plan_id                   # its plan_id
builtin_interfaces/Time effective_time   # the simulated instant it takes effect (request + latency)
