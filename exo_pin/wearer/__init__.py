"""The exoskeleton on the wearer: mount, combined model, augmented ground reactions, study.

``mount`` reads how the device sits on the wearer; ``device`` builds one Pinocchio model of the
human with the device (and load) added; ``motion`` closes the rear chains along the wearer's
motion; ``loads`` carries the added bodies' wrench on the feet; ``inverse`` solves the wearer's
moments; ``study`` runs the six conditions.
"""
