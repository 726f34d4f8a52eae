"""Setup for the analysis ament_python package."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'analysis'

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
    description='MCAP recorder/replay, Pareto-front analysis, spring model (Eq. 34), study.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'recorder=analysis.bags.recorder_node:main',
            'replay=analysis.bags.replay_cli:main',
            'reindex=analysis.bags.reindex_cli:main',
            'analyze=analysis.outputs.analyze_cli:main',
            'experiment=analysis.study.experiment_cli:main',
        ],
    },
)
