import os
import sys

# the synthetic-capture helpers live beside the tests
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
