"""PyBullet treadmill walker (no Gymnasium here)."""
