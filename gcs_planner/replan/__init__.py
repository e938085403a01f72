"""In-flight re-planning: where the new path starts (`start`), whether the mission still flown
enters a new collision zone (`conflict`), the new plan (`planning`), the whole re-plan against
a live vehicle with its timeline (`replan`) and what to do when no safe path exists (`policy`).
"""
