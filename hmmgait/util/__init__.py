"""Small helpers shared by the commands: progress bars, locating the authors' reference data."""
