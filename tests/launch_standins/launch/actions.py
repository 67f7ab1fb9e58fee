"""Stand-ins for ``launch.actions``: each records what it was given."""


class Action:
    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class DeclareLaunchArgument(Action):
    def __init__(self, name: str, *, default_value: str = "", description: str = "") -> None:
        super().__init__(name, default_value=default_value, description=description)
        self.name, self.default_value, self.description = name, default_value, description


class OpaqueFunction(Action):
    def __init__(self, *, function) -> None:
        super().__init__(function=function)
        self.function = function


class LogInfo(Action):
    pass


class RegisterEventHandler(Action):
    def __init__(self, event_handler) -> None:
        super().__init__(event_handler)
        self.event_handler = event_handler


class Shutdown(Action):
    pass
