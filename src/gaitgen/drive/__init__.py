"""Walking on command: a schedule of commands (gait names or speeds) driven through one CPG that never restarts (`control.steer.Driver`), its speed maps and what it measured."""
