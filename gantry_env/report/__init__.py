"""The project report's checks: its FK table, its circle and a floor line, the workspace figures."""
