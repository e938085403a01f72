"""MAVLink missions: item model, geodesy, file formats, the link and the mock autopilot."""
