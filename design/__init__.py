"""Design: the servo's motion for a prescribed output (motion), and the machine itself (machine/)."""
