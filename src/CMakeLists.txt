# src: targets are added here
