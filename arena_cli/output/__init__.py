"""What people look at: GIF and HTML replays, report pages, figures."""
