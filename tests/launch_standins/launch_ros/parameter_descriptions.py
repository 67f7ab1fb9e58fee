"""Stand-in for ``launch_ros.parameter_descriptions``."""


class ParameterValue:
    def __init__(self, value, *, value_type=None) -> None:
        self.value, self.value_type = value, value_type
