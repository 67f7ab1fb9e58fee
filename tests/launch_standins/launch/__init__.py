"""Stand-in for ``launch``: LaunchDescription and a context holding the launch arguments."""


class LaunchDescription:
    def __init__(self, entities: list) -> None:
        self.entities = list(entities)


class LaunchContext:
    """What ``LaunchConfiguration.perform`` reads: the launch arguments' values."""

    def __init__(self, configurations: dict[str, str]) -> None:
        self.launch_configurations = dict(configurations)
