"""Drake systems of the SAM: plants, IMU, low-pass filter, damping controllers.

One physical unit per module; none of them knows about scenarios.
"""
