# BenchMARL task bearing_formation/control_20hz (bearing_env.integrations.benchmarl.TaskConfig)
# 3 leaders, 3 two_link followers in 2-D, control at 20 Hz, u_max 100
horizon: null        # episode length in s; null: the scenario's own (30 s)
reward: tracking     # tracking | bearing | log
max_cycles: null     # steps per episode instead of the horizon
overrides: {}        # other Scenario fields, e.g. {u_max: 50.0, bearing_noise: 0.05}
features: all        # all | no_position (no own absolute position in the observation)
