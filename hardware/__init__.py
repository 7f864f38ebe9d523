"""Dynamixel backend on dynamixel-sdk (control tables as data, a bus, a backend)."""
