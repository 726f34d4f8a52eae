"""Setup for the system_tests package: the graph's system tests and a user law they register."""
from setuptools import setup

package_name = 'system_tests'

setup(
    name=package_name,
    version='0.1.0',
    packages=['example_laws'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Pareto stiffness maintainers',
    maintainer_email='maintainers@pareto-stiffness.dev',
    description='System tests of the node graph.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        # a law from outside the four packages, found by the controller, offline and study
        'altitude_lqr.laws': ['smooth_pd = example_laws:SmoothPD'],
    },
)
