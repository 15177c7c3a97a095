from setuptools import find_packages, setup

package_name = 'kcs_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', ['config/fastdds_localhost.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='Node plumbing shared by every KCS package: parameters, config, messages.',
    license='Apache-2.0',
)
