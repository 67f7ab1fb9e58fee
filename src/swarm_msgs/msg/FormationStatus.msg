# Formation state as seen by one agent, published on /uavN/formation_status.

std_msgs/Header header
uint32 uav_id
float64 formation_error           # m, |x_m - x_ref| to the planned formation slot of this UAV
geometry_msgs/Vector3 plan_deviation  # m, x_m - x_ref (world ENU): neighbour/leader-relative errors are differences
bool leader_heard                 # the slot moved with the leader's received state (reference "leader")
float64 velocity_disagreement     # m/s, mean |v_n - v_m| over heard neighbours
float64 consensus_delay           # tau in use, s
uint32[] neighbours_heard         # neighbour ids with a fresh state in the history
uint8 mode                        # UavState.MODE_* the agent is in
uint32 dropped_invalid            # neighbour/own messages dropped for NaN/inf fields
uint32 dropped_unknown_id         # dropped: sender id not a neighbour/unknown
uint32 dropped_stale              # dropped: stamp too old or from the future
uint32 dropped_injected_loss      # dropped on purpose by the loss-injection parameter
uint32 plans_rejected             # path messages rejected (empty, NaN)

# The safety filter (uav_agent.safety_filter, issue #25) on this answer and so far. Bags recorded
# before these fields lack them (report reads them as a filter that was off).
bool safety_active                # the filter runs in this agent
bool safety_changed               # this command is not the formation controller's: the filter changed it
bool safety_fallback              # no admissible command: the defined fallback flew (counted)
string safety_binding             # kind of the nearest limit when changed: terrain, obstacle, geofence, separation, moving_obstacle
float64 safety_deviation          # m/s^2, |u - u_nominal| of this command
float64 safety_barrier            # m, h(x): the best backup manoeuvre's smallest margin to every limit
uint32 safety_commands            # commands filtered so far
uint32 safety_changes             # of which changed
uint32 safety_fallbacks           # of which fallbacks
float64 safety_max_deviation      # m/s^2, the largest change so far
float64 safety_last_fallback      # s, stamp of the latest fallback (nan: none)
