"""Stand-in for ``launch_ros.actions``: Node records its arguments."""


class Node:
    def __init__(self, *, package: str, executable: str, name: str | None = None, namespace: str | None = None,
                 parameters: list | None = None, arguments: list | None = None, remappings: list | None = None,
                 additional_env: dict | None = None, output: str = "log") -> None:
        self.package, self.executable, self.name, self.namespace = package, executable, name, namespace
        self.parameters, self.arguments = list(parameters or []), list(arguments or [])
        self.remappings, self.additional_env, self.output = list(remappings or []), dict(additional_env or {}), output
