"""Source plugins: archive scanners that turn files into scenes and load them."""
