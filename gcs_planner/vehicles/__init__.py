"""The service's live links to its configured vehicles: one supervised link per vehicle
(`live_link`), the registry the service starts and stops (`links`), the vehicle's recent track
(`track`), state-change fan-out to event streams (`feed`) and the operator's commands
(`commands`)."""
