"""A plain qi script walking the robot to a pose, as a team's behaviour code would:

    python docs/qi_walk_example.py tcp://127.0.0.1:9559 [ALMotion|GaitgenWalk] [X Y THETA]

Against `gaitgen naoqi-sim` its ALMotion walks (the walk engine answers moveTo); on a Nao running
`gaitgen walk-service`, give GaitgenWalk. Prints where the robot ended relative to the goal.
"""

import math
import sys

import qi

url = sys.argv[1] if len(sys.argv) > 1 else "tcp://127.0.0.1:9559"
service = sys.argv[2] if len(sys.argv) > 2 else "ALMotion"
x, y, theta = (float(v) for v in sys.argv[3:6]) if len(sys.argv) > 5 else (1.0, 0.5, 1.57)
session = qi.Session()
session.connect(url)
motion = session.service("ALMotion")
walk = session.service(service)

motion.wakeUp()                                        # stiffness on, the stand pose (blocks)
x0, y0, t0 = motion.getRobotPosition(True)             # odometry: where it stands now
walk.moveTo(x, y, theta)                               # blocks until it stands at the pose
x1, y1, t1 = motion.getRobotPosition(True)
c, s = math.cos(t0), math.sin(t0)
goal = (x0 + c * x - s * y, y0 + s * x + c * y)
error_m = math.hypot(x1 - goal[0], y1 - goal[1])
error_rad = abs(math.remainder(t1 - t0 - theta, 2 * math.pi))
print(f"{service}.moveTo({x:g}, {y:g}, {theta:g}): ended {error_m * 100:.1f} cm and {error_rad:.3f} rad from the goal; "
      f"fallen: {motion.robotIsFallen()}")
