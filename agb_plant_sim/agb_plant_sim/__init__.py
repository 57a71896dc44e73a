"""agb_plant_sim: the rotor, gas bearing and piezo valve models of the active gas bearing rig, and their ROS 2 nodes."""
