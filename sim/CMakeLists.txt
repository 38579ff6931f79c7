# sim: targets are added here
