"""Stand-in for ``launch.event_handlers``."""


class OnProcessExit:
    def __init__(self, *, target_action, on_exit) -> None:
        self.target_action, self.on_exit = target_action, on_exit
