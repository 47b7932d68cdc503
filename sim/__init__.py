"""sim: the world coopnav navigates in (vehicle motion, DR error, comms, missions)."""
