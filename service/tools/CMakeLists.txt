# Command-line tools of the service (wingman-track).
