"""A third-party-style plant FMU for agrinav's FMI master, built with pythonfmu (FMI 2.0 CS).

A unicycle robot on flat ground with a 2-D LiDAR (N beams over 360 degrees, beam i at
-pi + i*2pi/N, robot frame) facing round obstacles. Inputs: v (m/s), omega (rad/s). Outputs:
the scan under the controller FMU's port names (scan.valid, scan.range[i]), odometry
(odometry.valid, odometry.v, odometry.yaw_rate) and the pose (x, y, theta). Pure Python
(no numpy), so it runs inside any embedded interpreter.
"""

import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

N_BEAMS = 90
OBSTACLES = [(1.6, 0.05, 0.15), (3.0, -0.6, 0.2)]  # (x m, y m, radius m), world frame
RANGE_MAX = 30.0


class AgriPlant(Fmi2Slave):
    author = "agrinav tests"
    description = "Unicycle robot with a 2-D LiDAR among round obstacles"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.v = 0.0
        self.omega = 0.0
        self.x = 0.0
        self.y = 0.0
        self.theta = 0.0
        self.ranges = [0.0] * N_BEAMS
        out = Fmi2Causality.output
        disc = Fmi2Variability.discrete
        self.register_variable(Real("v", causality=Fmi2Causality.input, start=0.0, variability=disc))
        self.register_variable(Real("omega", causality=Fmi2Causality.input, start=0.0, variability=disc))
        for name in ("x", "y", "theta"):
            self.register_variable(Real(name, causality=out, variability=disc))
        self.register_variable(
            Boolean("scan.valid", causality=out, variability=disc, getter=lambda: True), nested=False
        )
        self.register_variable(
            Boolean("odometry.valid", causality=out, variability=disc, getter=lambda: True), nested=False
        )
        self.register_variable(
            Real("odometry.v", causality=out, variability=disc, getter=lambda: self.v), nested=False
        )
        self.register_variable(
            Real("odometry.yaw_rate", causality=out, variability=disc, getter=lambda: self.omega),
            nested=False,
        )
        for i in range(N_BEAMS):
            self.register_variable(
                Real(f"scan.range[{i}]", causality=out, variability=disc, getter=lambda i=i: self.ranges[i]),
                nested=False,
            )
        self._scan()

    def _scan(self):
        for i in range(N_BEAMS):
            a = self.theta - math.pi + i * 2.0 * math.pi / N_BEAMS
            dx, dy = math.cos(a), math.sin(a)
            best = RANGE_MAX
            for ox, oy, r in OBSTACLES:
                fx, fy = self.x - ox, self.y - oy
                b = fx * dx + fy * dy
                c = fx * fx + fy * fy - r * r
                disc = b * b - c
                if disc >= 0.0:
                    t = -b - math.sqrt(disc)
                    if 0.0 < t < best:
                        best = t
            self.ranges[i] = best if best < RANGE_MAX else 0.0

    def exit_initialization_mode(self):
        self._scan()

    def do_step(self, current_time, step_size):
        self.x += self.v * math.cos(self.theta) * step_size
        self.y += self.v * math.sin(self.theta) * step_size
        self.theta += self.omega * step_size
        self._scan()
        return True
