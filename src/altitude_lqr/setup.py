"""Setup for the altitude_lqr ament_python package."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'altitude_lqr'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Pareto stiffness maintainers',
    maintainer_email='maintainers@pareto-stiffness.dev',
    description='Altitude laws as plug-ins (paper LQR Eqs. 12-14, LQR weights, PID, '
                'feed-forward), PD Eqs. 15-16; controller node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'controller=altitude_lqr.controller_node:main',
        ],
        # the altitude laws: user packages add theirs to the same group
        'altitude_lqr.laws': [
            'lqr_poles = altitude_lqr.laws:LqrPoles',
            'lqr_weights = altitude_lqr.laws:LqrWeights',
            'pid = altitude_lqr.laws:Pid',
            'lqr_feedforward = altitude_lqr.laws:LqrFeedforward',
        ],
    },
)
