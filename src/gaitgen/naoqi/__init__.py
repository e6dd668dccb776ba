"""The robot link: gaitgen's Nao behind NAOqi's services, and a result's gait sent to a Nao.

- `names`: joint and chain names as NAOqi spells them, the error NAOqi-style calls raise;
- `simulator`: one simulated Nao stepping in real time on its own thread (the DCM's 10 ms tick);
- `services`: ALMotion and ALMemory over `qi` in front of it, and `serve` (`gaitgen naoqi-sim`);
- `link`: a client session with a timeout on every call (a hung or lost robot raises `RobotLost`);
- `plan`: the commands a deploy will send, checked before anything moves;
- `deploy`: the one code path that runs a gait on a real Nao or on naoqi-sim (`gaitgen deploy`).

`qi` (the `gaitgen[nao]` extra) is imported only by `services` and `link`.
"""
