"""Setup for the system_tests package (tests only, nothing to run)."""
from setuptools import setup

package_name = 'system_tests'

setup(
    name=package_name,
    version='0.1.0',
    packages=[],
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
)
