# The client side: wingman::Client (what a planner links) and the CLI wingman.
