"""Metrics and reports (not shipped): ``validate/`` (predictions against the ground truth), ``bench/`` (speed
against error), the floor-map verb, the fixtures' comparison. ``ROOT``: the checkout whose captures/ and
reports/ they read and write."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
