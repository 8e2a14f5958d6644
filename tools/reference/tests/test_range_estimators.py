"""range_estimators.nearest_cluster: the same cases as post_test's NearestRadarCluster
tests, so the Python mirror the documented figures come from agrees with the engine."""
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from range_estimators import nearest_cluster  # noqa: E402


class NearestClusterTest(unittest.TestCase):
    def test_target_in_front_of_the_shore(self):
        self.assertAlmostEqual(nearest_cluster([55, 8.8, 44, 9.1, 45, 9.0, 46, 50, 60]), 9.0)

    def test_median_of_an_even_cluster(self):
        self.assertAlmostEqual(nearest_cluster([11.2, 10, 11, 10.5]), 10.75)

    def test_lone_returns_skipped_unless_nothing_agrees(self):
        self.assertAlmostEqual(nearest_cluster([3, 20, 20.4, 20.8]), 20.4)
        self.assertAlmostEqual(nearest_cluster([40, 5, 20]), 5)

    def test_gap_grows_with_range(self):
        self.assertAlmostEqual(nearest_cluster([10, 11.6, 20, 20.5]), 20.25)
        self.assertAlmostEqual(nearest_cluster([100, 104, 150, 151]), 102)


if __name__ == "__main__":
    unittest.main()
