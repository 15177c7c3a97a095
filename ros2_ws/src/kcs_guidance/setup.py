from glob import glob

from setuptools import find_packages, setup

package_name = 'kcs_guidance'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/scenarios', glob('scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='Paths, waypoint manager, ILOS guidance, PD heading control, metrics, in-process runner.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'path = kcs_guidance.path_node:main',
            'ilos = kcs_guidance.ilos_node:main',
            'pd_controller = kcs_guidance.pd_node:main',
        ],
    },
)
