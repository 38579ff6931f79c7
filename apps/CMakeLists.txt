# apps: targets are added here
