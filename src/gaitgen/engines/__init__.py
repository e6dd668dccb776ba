"""Physics engines besides MuJoCo, each driving the one `Controller`."""
