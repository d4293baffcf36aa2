"""Frame sources, ground-truth formats and synthetic scenes (:mod:`hmtt.datasets`)."""
