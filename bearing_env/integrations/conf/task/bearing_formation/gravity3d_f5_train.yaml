# BenchMARL task bearing_formation/gravity3d_f5_train (bearing_env.integrations.benchmarl.TaskConfig)
# 3 leaders, 5 point_mass_gravity followers in 3-D, control at 100 Hz, u_max 100
horizon: null        # episode length in s; null: the scenario's own (30 s)
reward: tracking     # tracking | bearing | log
max_cycles: null     # steps per episode instead of the horizon
overrides: {}        # other Scenario fields, e.g. {u_max: 50.0, bearing_noise: 0.05}
features: all        # all | no_position (no own absolute position in the observation)
