"""Fake devices on 127.0.0.1, behaving as the hardware does (quirks included): cameras and vehicles."""
